"""Policy and value MLPs (paper Sec. 3: Gaussian policy with a fixed diagonal covariance).

Both take *normalized* observations (see normalizer.py); shapes: obs (B, obs_dim).
"""
import math

import torch
from torch import nn

_ACT = {"relu": nn.ReLU, "tanh": nn.Tanh, "elu": nn.ELU}


def mlp(in_dim, hidden, out_dim, activation):
    """Linear layers of widths in_dim -> *hidden -> out_dim with `activation` between."""
    layers, d = [], in_dim
    for h in hidden:
        layers += [nn.Linear(d, int(h)), _ACT[activation]()]
        d = int(h)
    layers.append(nn.Linear(d, out_dim))
    return nn.Sequential(*layers)


class GaussianPolicy(nn.Module):
    """pi(a|s) = N(mu(s), diag(exp(log_std))^2) with a fixed, not learned, log_std.

    log_std is a buffer, so it is in the state_dict but never touched by the optimizer.
    """

    def __init__(self, obs_dim, act_dim, hidden, activation, log_std):
        super().__init__()
        self.mean_net = mlp(obs_dim, hidden, act_dim, activation)
        # Small last layer: the initial policy acts close to the mean action 0 (for PD
        # targets: close to the reference pose), as in the public RFC code.
        with torch.no_grad():
            self.mean_net[-1].weight.mul_(0.1)
            self.mean_net[-1].bias.zero_()
        # One value for every action dimension, or one per dimension (e.g. wider exploration
        # for the residual forces than for the PD targets).
        values = torch.as_tensor(log_std, dtype=torch.float32).flatten()
        self.register_buffer("log_std", values.expand(act_dim).clone() if values.numel() == 1 else values.clone())

    def forward(self, obs):
        """obs (B, obs_dim) -> mean action (B, act_dim)."""
        return self.mean_net(obs)

    def log_prob(self, obs, actions):
        """obs (B, obs_dim), actions (B, act_dim) -> log pi(a|s) (B,)."""
        mean = self.mean_net(obs)
        z = (actions - mean) * torch.exp(-self.log_std)
        return (-0.5 * z.pow(2) - self.log_std - 0.5 * math.log(2 * math.pi)).sum(-1)

    def sample(self, obs, generator):
        """obs (B, obs_dim) -> (actions (B, act_dim), log_prob (B,)); noise from `generator`."""
        mean = self.mean_net(obs)
        noise = torch.randn(mean.shape, generator=generator, dtype=mean.dtype)
        actions = mean + noise * torch.exp(self.log_std)
        logp = (-0.5 * noise.pow(2) - self.log_std - 0.5 * math.log(2 * math.pi)).sum(-1)
        return actions, logp


class ValueNet(nn.Module):
    """V(s): obs (B, obs_dim) -> (B,)."""

    def __init__(self, obs_dim, hidden, activation):
        super().__init__()
        self.net = mlp(obs_dim, hidden, 1, activation)

    def forward(self, obs):
        return self.net(obs).squeeze(-1)
