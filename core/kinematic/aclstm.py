"""Auto-conditioned LSTM baseline (Li et al. 2018): a 3-layer LSTM next-frame predictor
trained on its own outputs.

Normalized features (B, T, D). Over the (p + f)-frame window the input alternates
`gt_steps` ground-truth frames and `own_steps` frames of the network's own previous output
(auto-conditioning); the L2 loss is on the next frame at every step. Forecasting feeds the
p past frames, then only its own outputs. Residual output x_{k+1} = x_k + out(h).
"""
import dataclasses

import torch
from torch import nn

from .layers import Autoregressive, small_residual_


@dataclasses.dataclass
class ACLSTMConfig:
    """Architecture and optimization of the acLSTM baseline."""

    hidden: int = 256
    """LSTM width (the original: 1024)."""
    layers: int = 3
    """LSTM layers (the original: 3)."""
    gt_steps: int = 5
    """Consecutive ground-truth inputs in training (the original: 5)."""
    own_steps: int = 5
    """Consecutive own-output inputs in training (the original: 5)."""
    lr: float = 1e-3
    """Adam learning rate."""
    batch_size: int = 64
    """Windows per gradient step."""
    grad_clip: float = 10.0
    """Max global gradient norm (0: no clipping)."""


class ACLSTM(Autoregressive, nn.Module):
    stochastic = False

    def __init__(self, dim, past, future, cfg: ACLSTMConfig):
        super().__init__()
        self.dim, self.past, self.future, self.cfg = dim, past, future, cfg
        self.lstm = nn.LSTM(dim, cfg.hidden, num_layers=cfg.layers, batch_first=True)
        self.out = nn.Linear(cfg.hidden, dim)
        small_residual_(self.out)

    def step(self, x, state=None):
        """x (B, T, D) -> (next frames (B, T, D), LSTM state)."""
        y, state = self.lstm(x, state)
        return x + self.out(y), state

    def loss(self, window, generator=None):
        """Auto-conditioned rollout over the window; runs of ground truth are one LSTM call."""
        period = self.cfg.gt_steps + self.cfg.own_steps
        steps = window.shape[1] - 1
        preds, state, k, x_own = [], None, 0, None
        while k < steps:
            if k % period < self.cfg.gt_steps or x_own is None:
                n = min(self.cfg.gt_steps - k % period if k % period < self.cfg.gt_steps else 1, steps - k)
                y, state = self.step(window[:, k:k + n], state)
            else:
                n = 1
                y, state = self.step(x_own, state)
            preds.append(y)
            x_own = y[:, -1:]
            k += n
        pred = torch.cat(preds, dim=1)
        loss = ((pred - window[:, 1:]) ** 2).sum(-1).mean()
        return loss, {"loss": loss.item()}
