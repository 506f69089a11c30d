"""The acting half of the Collector's agent protocol, shared by the learner (PPO) and the
sampling workers (core.sampling.RolloutWorker): they hold .policy, .value_net, .generator."""
import numpy as np
import torch


class Acting:
    @torch.no_grad()
    def act(self, obs_norm):
        """Normalized obs (N, obs_dim) -> sampled actions (N, act_dim) float32, logp (N,), values (N,)."""
        obs = torch.as_tensor(obs_norm, dtype=torch.float32)
        actions, logp = self.policy.sample(obs, self.generator)
        return actions.numpy(), logp.numpy().astype(np.float64), self.value_net(obs).numpy().astype(np.float64)

    @torch.no_grad()
    def value(self, obs_norm):
        """Normalized obs (B, obs_dim) -> V (B,) float64."""
        return self.value_net(torch.as_tensor(obs_norm, dtype=torch.float32)).numpy().astype(np.float64)
