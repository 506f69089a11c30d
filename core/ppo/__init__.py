"""PPO in small modules (CleanRL spirit): one job per module, pure math where possible.

    config.py     PPOConfig, ppo_config(preset, **overrides), PRESETS ("paper", "fast")
    networks.py   GaussianPolicy (fixed log std), ValueNet, mlp
    acting.py     Acting: act/value of the Collector's agent protocol (learner and sampling workers)
    normalizer.py RunningNormalizer (batched Welford/Chan, clip, state_dict)
    gae.py        gae(rewards, values, dones, truncated, terminal_values, last_values, gamma, lam)
    losses.py     clipped_surrogate, value_loss
    rollout.py    Collector(env, agent).collect(T) -> Rollout; the VecEnv protocol
    trainer.py    PPO(obs_dim, act_dim, config): act, update, mean_action, state_dict
    inference.py  InferencePolicy: normalizer + policy mean for test time

Training jobs (budgets, checkpoints, SIGTERM, resume) live in core.jobs.
"""
from .config import PRESETS, PPOConfig, ppo_config
from .gae import gae
from .inference import InferencePolicy
from .normalizer import RunningNormalizer
from .rollout import Collector, Rollout
from .trainer import PPO

__all__ = ["PPO", "PPOConfig", "PRESETS", "Collector", "InferencePolicy", "Rollout",
           "RunningNormalizer", "gae", "ppo_config"]
