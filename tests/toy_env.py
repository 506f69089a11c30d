"""A real but trivial batched environment for the PPO and job tests (VecEnv protocol).

N point masses in the plane, each with a target; the action is a velocity command clipped
to [-1, 1] per axis, moving the point by `speed` per step. The optimal policy is known:
head straight for the target at full speed and stay there (see `optimal_action`).

Rewards mimic the imitation env's shape: reward = 0.9 * reach + 0.1 * effort, where
reach = exp(-4 d^2) plays the imitation reward (info['imitation_reward']) and the action
size plays the residual force (info['residual_force']). An episode fails (done, not
truncated) when the point leaves [-1.2, 1.2]^2, and is truncated after `horizon` steps.
"""
import json
import os

import numpy as np


class PointMassEnv:
    def __init__(self, num_envs=16, horizon=32, speed=0.15, seed=0, step_delay=0.0):
        self.num_envs, self.dim = int(num_envs), 2
        self.obs_dim, self.act_dim = 2 * self.dim, self.dim
        self.horizon, self.speed, self.step_delay = horizon, speed, step_delay
        self.rng = np.random.default_rng(seed)
        self.pos = np.zeros((self.num_envs, self.dim))
        self.target = np.zeros((self.num_envs, self.dim))
        self.t = np.zeros(self.num_envs, dtype=np.int64)

    def _obs(self):
        return np.concatenate([self.pos, self.target], 1).astype(np.float32)

    def _start(self, mask):
        k = int(mask.sum())
        self.pos[mask] = self.rng.uniform(-1, 1, (k, self.dim))
        self.target[mask] = self.rng.uniform(-1, 1, (k, self.dim))
        self.t[mask] = 0

    def reset(self, seed=None):
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        self._start(np.ones(self.num_envs, bool))
        return self._obs()

    def optimal_action(self):
        d = self.target - self.pos
        return np.clip(d / self.speed, -1, 1)

    def step(self, actions):
        if self.step_delay:
            import time
            time.sleep(self.step_delay)
        a = np.clip(np.asarray(actions, dtype=np.float64), -1, 1)
        self.pos = self.pos + self.speed * a
        self.t += 1
        dist2 = ((self.pos - self.target) ** 2).sum(1)
        reach = np.exp(-4.0 * dist2)
        effort = np.exp(-(a**2).mean(1))
        reward = 0.9 * reach + 0.1 * effort
        failed = np.abs(self.pos).max(1) > 1.2
        truncated = (self.t >= self.horizon) & ~failed
        done = failed | truncated
        terminal_obs = self._obs()
        if done.any():
            self._start(done)
        info = {
            "terminal_obs": terminal_obs,
            "truncated": truncated,
            "terms": {"reach": reach, "effort": effort},
            "imitation_reward": reach,
            "residual_force": np.linalg.norm(a, axis=1),
        }
        return self._obs(), reward, done, info

    def state_dict(self):
        return {"rng": json.dumps(self.rng.bit_generator.state)}

    def load_state_dict(self, d):
        self.rng.bit_generator.state = json.loads(d["rng"])


# PPO settings that learn this task in a couple of seconds on one core: small nets, a
# wider exploration std than the humanoid's (actions here are in [-1, 1], not radians).
TOY_PPO = dict(samples_per_iter=512, minibatch_size=128, epochs=4, policy_hidden=(32, 32),
               value_hidden=(32, 32), log_std=-1.0, policy_lr=1e-3, value_lr=3e-3,
               max_grad_norm=1.0, num_threads=1)


class LosesWorkerOnce(PointMassEnv):
    """A PointMassEnv whose process dies (os._exit, as a killed node would) at its
    `die_at_step`-th step, once: whichever worker removes the marker file dies, so the
    others and the replacement live."""

    def __init__(self, marker, die_at_step=5, **kwargs):
        super().__init__(**kwargs)
        self.marker, self.die_at_step, self.steps = marker, die_at_step, 0

    def step(self, actions):
        self.steps += 1
        if self.steps == self.die_at_step:
            try:
                os.remove(self.marker)
            except FileNotFoundError:
                pass
            else:
                os._exit(1)
        return super().step(actions)


class AlwaysDies(PointMassEnv):
    """A worker process that dies at its first step, every time (the give-up path)."""

    def step(self, actions):
        os._exit(1)
