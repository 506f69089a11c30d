"""Collect T steps from a batched environment (VecEnv) with the current policy.

The VecEnv protocol (implemented by core.envs and by the tests' toy env):

    num_envs, obs_dim, act_dim: int
    reset(seed=None) -> obs (N, obs_dim)
    step(actions (N, act_dim)) -> obs (N, obs_dim), reward (N,), done (N,) bool, info
        Finished envs are reset automatically: the returned obs is the new episode's first.
        info['terminal_obs'] (N, obs_dim): last obs of finished episodes (for bootstrapping)
        info['truncated'] (N,) bool: ended by time limit / end of clip, not by failure
        info['terms']: {name: (N,)} per-step reward terms (logged as means)
        optional info['imitation_reward'] (N,): reward without the residual-force term
        optional info['residual_force'] (N,): residual force magnitude this step
        optional info['unstable'] (N,) bool: the simulation blew up (counted and logged)
    state_dict() -> dict, load_state_dict(d)   (RNG state etc.; may be empty)
"""
import dataclasses

import numpy as np


@dataclasses.dataclass
class Rollout:
    """T steps of N envs. Observations are stored normalized, as the policy saw them."""

    obs: np.ndarray  # (T, N, obs_dim) float32, normalized
    actions: np.ndarray  # (T, N, act_dim) float32
    logp: np.ndarray  # (T, N) log pi(a|s) at collection time
    values: np.ndarray  # (T, N) V(s_t)
    rewards: np.ndarray  # (T, N)
    dones: np.ndarray  # (T, N) bool, episode ended after this step (failure or truncation)
    truncated: np.ndarray  # (T, N) bool, subset of dones ended by time limit
    terminal_values: np.ndarray  # (T, N) V(terminal obs) where truncated, else 0
    last_values: np.ndarray  # (N,) V(obs after the last step)
    stats: dict  # per-iteration means, see Collector.collect

    @property
    def num_samples(self):
        return self.rewards.size


class Collector:
    """Steps `env` with `agent` and keeps per-env episode accumulators across iterations.

    `agent` needs: normalizer (RunningNormalizer), act(obs_norm) -> (actions, logp, values),
    value(obs_norm) -> values (numpy in, numpy out). The trainer's PPO class is one.
    """

    def __init__(self, env, agent):
        self.env, self.agent = env, agent
        n = env.num_envs
        self.obs = None
        self._ep_return = np.zeros(n)
        self._ep_imitation = np.zeros(n)
        self._ep_len = np.zeros(n, dtype=np.int64)

    def reset(self, seed=None):
        """Start fresh episodes in every env (seed=None: continue the env's own RNG)."""
        self.obs = np.asarray(self.env.reset(seed=seed))
        self._ep_return[:] = 0.0
        self._ep_imitation[:] = 0.0
        self._ep_len[:] = 0

    def collect(self, T, should_stop=None):
        """Collect T steps of every env; returns a Rollout, or None when should_stop() turned
        true mid-way (the partial data is dropped: the caller is shutting down).

        Rollout.stats: reward_mean, terms {name: mean}, residual_force_mean (None if the env
        does not report it), unstable (count), and over the episodes that *finished* in this
        batch: episodes, return, imitation_return, episode_len (None when none finished).
        """
        if self.obs is None:
            self.reset()
        env, agent, norm = self.env, self.agent, self.agent.normalizer
        n, od, ad = env.num_envs, env.obs_dim, env.act_dim
        buf = {
            "obs": np.zeros((T, n, od), np.float32),
            "actions": np.zeros((T, n, ad), np.float32),
            "logp": np.zeros((T, n)),
            "values": np.zeros((T, n)),
            "rewards": np.zeros((T, n)),
            "dones": np.zeros((T, n), bool),
            "truncated": np.zeros((T, n), bool),
            "terminal_values": np.zeros((T, n)),
        }
        term_sums, force_sum, has_force, unstable = {}, 0.0, False, 0
        ep_returns, ep_imitation, ep_lens = [], [], []
        for t in range(T):
            if should_stop is not None and should_stop():
                return None
            norm.update(self.obs)
            obs_n = norm(self.obs)
            actions, logp, values = agent.act(obs_n)
            next_obs, reward, done, info = env.step(actions)
            reward = np.asarray(reward, dtype=np.float64)
            if not (np.isfinite(reward).all() and np.isfinite(next_obs).all()):
                # One NaN would poison the normalizer and the networks, and then every later
                # checkpoint: fail loudly instead. Unstable simulations are the env's to end.
                raise FloatingPointError(
                    "the environment returned a non-finite reward or observation; it must end "
                    "unstable episodes itself (and report them in info['unstable'])")
            truncated = np.asarray(info.get("truncated", np.zeros(n, bool)), dtype=bool)
            done = np.asarray(done, dtype=bool) | truncated
            buf["obs"][t], buf["actions"][t], buf["logp"][t], buf["values"][t] = obs_n, actions, logp, values
            buf["rewards"][t], buf["dones"][t], buf["truncated"][t] = reward, done, truncated
            if truncated.any():
                # Time-limit ends keep their future: bootstrap from the true last obs, which
                # auto-reset has replaced in next_obs. Normalized with the current statistics
                # but not folded into them (it is never acted on).
                term = np.asarray(info["terminal_obs"])[truncated]
                buf["terminal_values"][t, truncated] = agent.value(norm(term))
            for name, v in info.get("terms", {}).items():
                term_sums[name] = term_sums.get(name, 0.0) + float(np.sum(v))
            if "residual_force" in info:
                has_force = True
                force_sum += float(np.sum(info["residual_force"]))
            if "unstable" in info:
                unstable += int(np.sum(info["unstable"]))
            imitation = np.asarray(info.get("imitation_reward", reward), dtype=np.float64)
            self._ep_return += reward
            self._ep_imitation += imitation
            self._ep_len += 1
            if done.any():
                ep_returns += self._ep_return[done].tolist()
                ep_imitation += self._ep_imitation[done].tolist()
                ep_lens += self._ep_len[done].tolist()
                self._ep_return[done] = 0.0
                self._ep_imitation[done] = 0.0
                self._ep_len[done] = 0
            self.obs = np.asarray(next_obs)
        # The bootstrap value of the obs after the last step uses the statistics as they
        # are now; the obs is folded into them at the start of the next collect().
        last_values = agent.value(norm(self.obs))
        steps = T * n
        mean = lambda xs: float(np.mean(xs)) if xs else None  # noqa: E731
        stats = {
            "reward_mean": float(buf["rewards"].mean()),
            "terms": {k: v / steps for k, v in term_sums.items()},
            "residual_force_mean": force_sum / steps if has_force else None,
            "unstable": unstable,
            "episodes": len(ep_lens),
            "return": mean(ep_returns),
            "imitation_return": mean(ep_imitation),
            "episode_len": mean(ep_lens),
        }
        return Rollout(last_values=np.asarray(last_values, dtype=np.float64), stats=stats, **buf)
