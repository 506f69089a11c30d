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
