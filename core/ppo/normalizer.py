"""Running observation normalization (the public RFC code's ZFilter, batched).

Statistics are float64 numpy; the batched update is Chan et al.'s parallel combination of
(count, mean, M2), exact for any split of the data, so updating with N envs at once equals
feeding the rows one by one (Welford) up to rounding.
"""
import numpy as np
import torch


class RunningNormalizer:
    """(x - mean) / sqrt(var + eps), clipped to [-clip, clip]; var is the population variance."""

    def __init__(self, dim, clip=5.0, eps=1e-8, enabled=True):
        self.dim, self.clip, self.eps, self.enabled = int(dim), float(clip), float(eps), bool(enabled)
        self.count = 0.0
        self.mean = np.zeros(self.dim)
        self.m2 = np.zeros(self.dim)  # sum of squared deviations from the mean

    @property
    def var(self):
        """(dim,) population variance; 1 before any data, so early outputs are just centred."""
        return self.m2 / self.count if self.count > 0 else np.ones(self.dim)

    def update(self, x):
        """Fold a batch x (B, dim) into the statistics (no-op when disabled)."""
        if not self.enabled:
            return
        x = np.asarray(x, dtype=np.float64).reshape(-1, self.dim)
        if x.shape[0] == 0:
            return
        mean_b = x.mean(0)
        self._combine(x.shape[0], mean_b, ((x - mean_b) ** 2).sum(0))

    def merge(self, other):
        """Fold in the statistics of another normalizer of the same dim (e.g. what a sampling
        worker saw this iteration): the same result as updating with its data."""
        if self.enabled and other.count > 0:
            self._combine(other.count, other.mean, other.m2)

    def _combine(self, n_b, mean_b, m2_b):
        n = self.count + n_b
        delta = mean_b - self.mean
        self.mean = self.mean + delta * (n_b / n)
        self.m2 = self.m2 + m2_b + delta**2 * (self.count * n_b / n)
        self.count = n

    def __call__(self, x):
        """x (..., dim) -> normalized float32 (..., dim); identity (as float32) when disabled."""
        x = np.asarray(x, dtype=np.float64)
        if not self.enabled:
            return x.astype(np.float32)
        z = (x - self.mean) / np.sqrt(self.var + self.eps)
        return np.clip(z, -self.clip, self.clip).astype(np.float32)

    def state_dict(self):
        """Tensors and floats only, so a checkpoint loads with torch.load(weights_only=True)."""
        return {
            "count": float(self.count),
            "mean": torch.from_numpy(self.mean.copy()),
            "m2": torch.from_numpy(self.m2.copy()),
            "clip": self.clip,
            "eps": self.eps,
            "enabled": self.enabled,
        }

    def load_state_dict(self, d):
        mean = np.asarray(d["mean"], dtype=np.float64)
        if mean.shape != (self.dim,):
            raise ValueError(f"normalizer state has dim {mean.shape}, expected ({self.dim},)")
        self.count = float(d["count"])
        self.mean = mean.copy()
        self.m2 = np.asarray(d["m2"], dtype=np.float64).copy()
        self.clip, self.eps, self.enabled = float(d["clip"]), float(d["eps"]), bool(d["enabled"])
