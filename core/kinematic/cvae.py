"""The CVAE kinematic policy kappa(x[t:t+f] | x[t-p:t], z) of the paper (Sec. 5, Eq. 6).

All tensors are normalized features (core.kinematic.dataset.Normalizer), batch first:
past (B, p, D), future (B, f, D), z (B, z_dim).

    past encoder     GRU over x[t-p:t]                       -> h_p (B, H)
    future encoder   GRU over x[t:t+f]                       -> h_f (B, H)
    posterior        q(z | past, future) = N(mu, diag(exp(logvar))), MLP([h_p, h_f])
    prior            p(z) = N(0, I)   (the paper's Gaussian prior; not a learned one)
    decoder          GRUCell, input [x_{k-1}, h_p, z], initial state MLP([h_p, z]);
                     x_k = x_{k-1} + Linear(state): a residual step from its own previous
                     output (autoregressive, also in training: no teacher forcing), x_{t-1} = last past frame
    loss             ELBO with a fixed-variance Gaussian likelihood (in training, the past may
                     carry noise, cfg.past_noise, so that simulated pasts forecast like real ones):
                     recon = mean over batch and frames of sum_D (x_hat - x)^2,
                     kl = mean over batch of KL(q || N(0, I)),  loss = recon + beta * kl
"""
import dataclasses

import torch
from torch import nn

from ..config_util import ConfigError
from .layers import small_residual_


@dataclasses.dataclass
class CVAEConfig:
    """Architecture and optimization of the CVAE."""

    enc_hidden: int = 128
    """GRU width of the past and the future encoders."""
    dec_hidden: int = 256
    """GRU width of the decoder."""
    mlp_hidden: int = 128
    """Hidden width of the posterior MLP."""
    z_dim: int = 32
    """Latent size."""
    beta: float = 0.1
    """Weight of the KL term (1.0 = the plain ELBO with unit-variance likelihood up to a factor 2)."""
    lr: float = 1e-3
    """Adam learning rate."""
    batch_size: int = 64
    """Windows per gradient step."""
    grad_clip: float = 10.0
    """Max global gradient norm (0: no clipping)."""
    past_noise: float = 0.0
    """Std of Gaussian noise added to the (normalized) past in training; the future to forecast
    stays clean. In dual-policy control every forecast after an episode's first starts from a
    simulated past, which is never exactly a clip's. The bundled model has 0.1; measured on
    simulated pasts (after the still-feature fix, core.kinematic.dataset.STILL_STD) its
    forecasts keep the walker's direction as well as a model without it (median 10 against 12
    degrees off), so the gain, if any, is small."""

    def __post_init__(self):
        if not self.past_noise >= 0:
            raise ConfigError(f"cvae.past_noise must be >= 0 (std of normalized features), got {self.past_noise!r}")


class CVAE(nn.Module):
    stochastic = True

    def __init__(self, dim, past, future, cfg: CVAEConfig):
        super().__init__()
        self.dim, self.past, self.future, self.cfg = dim, past, future, cfg
        h, hd, z = cfg.enc_hidden, cfg.dec_hidden, cfg.z_dim
        self.past_rnn = nn.GRU(dim, h, batch_first=True)
        self.future_rnn = nn.GRU(dim, h, batch_first=True)
        self.posterior = nn.Sequential(nn.Linear(2 * h, cfg.mlp_hidden), nn.Tanh(), nn.Linear(cfg.mlp_hidden, 2 * z))
        self.dec_init = nn.Sequential(nn.Linear(h + z, hd), nn.Tanh())
        self.dec_cell = nn.GRUCell(dim + h + z, hd)
        self.dec_out = nn.Linear(hd, dim)
        small_residual_(self.dec_out)

    def encode_past(self, past):
        """(B, p, D) -> h_p (B, H)."""
        return self.past_rnn(past)[1][0]

    def encode(self, past, future):
        """-> (mu, logvar), each (B, z_dim), of q(z | past, future)."""
        h_p = self.encode_past(past)
        h_f = self.future_rnn(future)[1][0]
        mu, logvar = self.posterior(torch.cat([h_p, h_f], dim=1)).chunk(2, dim=1)
        return mu, logvar.clamp(-10.0, 10.0)

    def decode(self, past, z, h_p=None):
        """Forecast (B, f, D) from past (B, p, D) and z (B, z_dim)."""
        h_p = self.encode_past(past) if h_p is None else h_p
        cond = torch.cat([h_p, z], dim=1)
        state = self.dec_init(cond)
        x = past[:, -1]
        out = []
        for _ in range(self.future):
            state = self.dec_cell(torch.cat([x, cond], dim=1), state)
            x = x + self.dec_out(state)
            out.append(x)
        return torch.stack(out, dim=1)

    def loss(self, window, generator=None):
        """window (B, p + f, D) -> (loss, {"recon", "kl", "loss"} floats)."""
        past, future = window[:, :self.past], window[:, self.past:]
        if self.cfg.past_noise > 0 and self.training:
            past = past + self.cfg.past_noise * torch.randn(past.shape, generator=generator, dtype=past.dtype)
        mu, logvar = self.encode(past, future)
        eps = torch.randn(mu.shape, generator=generator, dtype=mu.dtype)
        z = mu + eps * torch.exp(0.5 * logvar)
        recon = ((self.decode(past, z) - future) ** 2).sum(-1).mean()
        kl = 0.5 * (mu ** 2 + logvar.exp() - 1.0 - logvar).sum(-1).mean()
        loss = recon + self.cfg.beta * kl
        return loss, {"loss": loss.item(), "recon": recon.item(), "kl": kl.item()}

    @torch.no_grad()
    def forecast(self, past, n_samples=1, generator=None, return_z=False):
        """past (B, p, D) -> (n_samples, B, f, D), z ~ N(0, I) drawn from `generator`;
        with return_z also the latent codes used, (n_samples, B, z_dim)."""
        b = past.shape[0]
        h_p = self.encode_past(past)
        z = torch.randn((n_samples * b, self.cfg.z_dim), generator=generator, dtype=past.dtype)
        rep = lambda t: t.repeat(n_samples, *([1] * (t.dim() - 1)))  # noqa: E731
        out = self.decode(rep(past), z, rep(h_p)).reshape(n_samples, b, self.future, self.dim)
        return (out, z.reshape(n_samples, b, -1)) if return_z else out
