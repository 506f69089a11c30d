"""The deterministic test-time policy: normalizer + policy mean, nothing else.

    pol = InferencePolicy.from_ppo(ppo)           # or load_policy(job_dir) in core.jobs
    actions = pol(obs)                            # raw obs (N, obs_dim) -> (N, act_dim)
    state, meta = pol.state_dict(), pol.meta      # what policy.pt / policy.json store
"""
import numpy as np
import torch

from ..config_util import ConfigError
from .networks import GaussianPolicy
from .normalizer import RunningNormalizer


class InferencePolicy:
    """Mean action of a trained Gaussian policy on raw observations (statistics frozen)."""

    def __init__(self, meta):
        """meta: obs_dim, act_dim, hidden, activation, log_std (JSON-able, see from_ppo)."""
        self.meta = dict(meta)
        self.policy = GaussianPolicy(meta["obs_dim"], meta["act_dim"], tuple(meta["hidden"]),
                                     meta["activation"], meta["log_std"])
        self.policy.eval()
        self.normalizer = RunningNormalizer(meta["obs_dim"])

    @classmethod
    def from_ppo(cls, ppo):
        cfg = ppo.config
        pol = cls({"obs_dim": ppo.obs_dim, "act_dim": ppo.act_dim, "hidden": list(cfg.policy_hidden),
                   "activation": cfg.activation, "log_std": ppo.policy.log_std.tolist()})
        pol.load_state_dict({"policy": ppo.policy.state_dict(), "normalizer": ppo.normalizer.state_dict()})
        return pol

    @torch.no_grad()
    def __call__(self, obs):
        """obs (N, obs_dim) or (obs_dim,) -> mean action of the same leading shape, float32."""
        obs = np.asarray(obs)
        x = torch.as_tensor(self.normalizer(obs.reshape(-1, self.meta["obs_dim"])), dtype=torch.float32)
        return self.policy(x).numpy().reshape(obs.shape[:-1] + (self.meta["act_dim"],))

    def check_fits(self, env, where):
        """ConfigError naming `where` unless this policy's observation and action sizes are the env's
        (a job trained by an older version, whose state has changed since, must be trained again)."""
        have = (self.meta["obs_dim"], self.meta["act_dim"])
        if have != (env.obs_dim, env.act_dim):
            raise ConfigError(f"{where}: the policy was trained with observations of size {have[0]} and actions of "
                             f"size {have[1]}, this version's environment has {env.obs_dim} and {env.act_dim}: "
                             "train the job again")
        return self

    def state_dict(self):
        return {"policy": self.policy.state_dict(), "normalizer": self.normalizer.state_dict()}

    def load_state_dict(self, d):
        self.policy.load_state_dict(d["policy"])
        self.normalizer.load_state_dict(d["normalizer"])
