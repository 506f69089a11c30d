"""Small shared pieces of the forecasting networks."""
import torch
from torch import nn


def small_residual_(linear: nn.Linear, scale=0.01):
    """Shrink the output layer of a residual step x_k = x_{k-1} + linear(h): an untrained
    model then forecasts nearly the zero-velocity motion instead of a drift that grows with
    the horizon (60 accumulated random steps)."""
    with torch.no_grad():
        linear.weight.mul_(scale)
        linear.bias.zero_()
    return linear


class Autoregressive:
    """The deterministic forecast of a recurrent model with step(x, state) -> (next frames,
    state) (ERD, acLSTM): read the past, then feed each predicted frame back in."""

    @torch.no_grad()
    def forecast(self, past, n_samples=1, generator=None):
        """past (B, p, D) -> (1, B, f, D) (deterministic: n_samples is ignored)."""
        pred, state = self.step(past)
        x, out = pred[:, -1:], [pred[:, -1:]]
        for _ in range(self.future - 1):
            x, state = self.step(x, state)
            out.append(x)
        return torch.cat(out, dim=1)[None]
