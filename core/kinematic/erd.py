"""ERD-style baseline (Fragkiadaki et al. 2015): encoder MLP -> 2-layer LSTM -> decoder MLP.

Deterministic next-frame predictor on normalized features (B, T, D). Trained with L2 and
teacher forcing on every step of the (p + f)-frame window (input x_k, target x_{k+1});
forecasting feeds the past, then its own outputs for f frames. Output is a residual step
x_{k+1} = x_k + dec(h) (as for every model here; the original ERD predicts the frame).
"""
import dataclasses

from torch import nn

from .layers import Autoregressive, small_residual_


@dataclasses.dataclass
class ERDConfig:
    """Architecture and optimization of the ERD baseline."""

    hidden: int = 256
    """Width of the encoder/decoder MLPs and of the LSTM."""
    layers: int = 2
    """LSTM layers (ERD: 2)."""
    lr: float = 1e-3
    """Adam learning rate."""
    batch_size: int = 64
    """Windows per gradient step."""
    grad_clip: float = 10.0
    """Max global gradient norm (0: no clipping)."""


class ERD(Autoregressive, nn.Module):
    stochastic = False

    def __init__(self, dim, past, future, cfg: ERDConfig):
        super().__init__()
        self.dim, self.past, self.future, self.cfg = dim, past, future, cfg
        h = cfg.hidden
        self.enc = nn.Sequential(nn.Linear(dim, h), nn.ReLU(), nn.Linear(h, h))
        self.lstm = nn.LSTM(h, h, num_layers=cfg.layers, batch_first=True)
        self.dec = nn.Sequential(nn.Linear(h, h), nn.ReLU(), nn.Linear(h, dim))
        small_residual_(self.dec[-1])

    def step(self, x, state=None):
        """x (B, T, D) -> (next frames (B, T, D), LSTM state)."""
        y, state = self.lstm(self.enc(x), state)
        return x + self.dec(y), state

    def loss(self, window, generator=None):
        pred, _ = self.step(window[:, :-1])
        loss = ((pred - window[:, 1:]) ** 2).sum(-1).mean()
        return loss, {"loss": loss.item()}
