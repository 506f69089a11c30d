"""PPO settings: one dataclass, two presets ("paper", "fast").

    cfg = ppo_config("fast", seed=3)            # a preset with overrides
    cfg = ppo_config("paper", **json_dict)      # unknown keys raise ConfigError
    cfg = from_dict(PPOConfig, json_dict)       # plain defaults (= "paper") plus the dict
"""
import dataclasses

from ..config_util import ConfigError, from_dict


@dataclasses.dataclass(frozen=True)
class PPOConfig:
    """Proximal Policy Optimization with a fixed-std Gaussian policy (paper Sec. 3)."""

    seed: int = 0
    """Seeds torch (network init, action noise), numpy (minibatch order) and env resets."""
    num_threads: int = 1
    """torch.set_num_threads. Excluded from the config hash (a job may resume elsewhere), but
    bit-for-bit reproducibility needs the same count (float reductions change order)."""
    gamma: float = 0.95
    """Discount factor."""
    gae_lambda: float = 0.95
    """GAE lambda (bias/variance trade-off of the advantage estimate)."""
    clip: float = 0.2
    """PPO ratio clip epsilon."""
    samples_per_iter: int = 50_000
    """Environment steps collected per iteration (rounded up to a multiple of num_envs)."""
    minibatch_size: int = 2048
    """Samples per gradient step."""
    epochs: int = 10
    """Passes over each iteration's batch."""
    policy_hidden: tuple[int, ...] = (512, 256)
    """Hidden layer widths of the policy MLP."""
    value_hidden: tuple[int, ...] = (512, 256)
    """Hidden layer widths of the value MLP."""
    activation: str = "relu"
    """Hidden activation of both MLPs: relu, tanh or elu."""
    log_std: float = -2.3
    """Fixed log standard deviation of every action dimension (not learned); -2.3 ~ std 0.1."""
    policy_lr: float = 5e-5
    """Adam learning rate of the policy."""
    value_lr: float = 3e-4
    """Adam learning rate of the value function."""
    max_grad_norm: float | None = 40.0
    """Clip each network's gradient norm to this (None: no clipping). The public RFC code
    clips the policy gradient at 40, a guard against rare huge steps rather than a tuning knob."""
    normalize_advantages: bool = True
    """Standardize advantages over the whole iteration batch (as the public RFC code does)."""
    normalize_obs: bool = True
    """Running mean/std observation normalization, updated while collecting."""
    obs_clip: float = 5.0
    """Normalized observations are clipped to [-obs_clip, obs_clip]."""
    target_kl: float | None = None
    """None: the policy learns at policy_lr throughout. A number: after each update the policy's
    learning rate is divided by 1.5 when the update's mean approx_kl was above twice this, and
    multiplied by 1.5 (up to policy_lr, down to policy_lr / 100) when it was below half: the
    rate follows how far each update moves the policy (core.ppo.trainer.adapt_rate). Why: a
    long synthesizer training at policy_lr 1e-4 and std 0.1 ran at approx_kl 0.1-0.2 with half
    its ratios clipped for 10 M samples, and its falls went up and down instead of down."""

    def __post_init__(self):
        checks = [
            (0.0 < self.gamma <= 1.0, "gamma must be in (0, 1]"),
            (0.0 <= self.gae_lambda <= 1.0, "gae_lambda must be in [0, 1]"),
            (self.clip > 0.0, "clip must be positive"),
            (self.samples_per_iter >= 1, "samples_per_iter must be >= 1"),
            (self.minibatch_size >= 1, "minibatch_size must be >= 1"),
            (self.epochs >= 1, "epochs must be >= 1"),
            (self.num_threads >= 1, "num_threads must be >= 1"),
            (self.activation in ACTIVATIONS, f"activation must be one of {ACTIVATIONS}"),
            (self.policy_lr > 0 and self.value_lr > 0, "learning rates must be positive"),
            (self.max_grad_norm is None or self.max_grad_norm > 0, "max_grad_norm must be > 0 or null"),
            (self.obs_clip > 0, "obs_clip must be positive"),
            (self.target_kl is None or self.target_kl > 0, "target_kl must be > 0 or null"),
            (all(int(h) >= 1 for h in self.policy_hidden + self.value_hidden), "hidden sizes must be >= 1"),
        ]
        for ok, msg in checks:
            if not ok:
                raise ConfigError(f"PPOConfig: {msg}")


ACTIVATIONS = ("relu", "tanh", "elu")

# Settings that do not change what is learned; left out of the checkpoint's config hash
# so that a job can be resumed on a machine with another core count.
HASH_EXCLUDE = ("num_threads",)

PRESETS = {
    # The paper / its public configuration (DESIGN.md): ~1 day on 20 cores per policy.
    "paper": {},
    # A 10-minute budget on 2 cores gives roughly 1-2 M humanoid steps. The paper's 50k
    # samples/iter would leave only ~20-40 updates, so: small batches for many updates,
    # bigger learning rates to make each update count (the ratio clip still bounds each
    # policy step), fewer epochs so an update does not dominate a short iteration, and
    # (256, 128) nets: the update costs ~3x less than (512, 256) and a 70-D observation
    # does not need more. gamma/lambda/log_std stay the paper's: they belong to the task's
    # time scale (30 Hz) and the action's physical scale (PD targets in radians), not to
    # the budget.
    "fast": {
        "samples_per_iter": 4096,
        "minibatch_size": 512,
        "epochs": 5,
        "policy_hidden": (256, 128),
        "value_hidden": (256, 128),
        # 1e-4, not 3e-4 (measured on 05_06, 10 min, ~1.05 M samples, 1 sim thread): 3e-4 took
        # too big policy steps (clip_frac 0.5-0.57, approx_kl climbing 0.05 -> 0.15) for no gain
        # in return (38.9 against 39.8 and 36.5 for two seeds of 1e-4); 1e-4 keeps clip_frac
        # 0.12-0.37 and approx_kl <= 0.04. 5e-5 (the paper's) learns too slowly at this budget.
        "policy_lr": 1e-4,
        "value_lr": 1e-3,
        "max_grad_norm": 1.0,  # higher lr: clipping now matters, keep steps bounded
        # num_threads stays 1: on 2 cores shared with the simulator (and other jobs), two
        # torch threads measured 4-15x *slower* per update than one under load (spinning
        # threads oversubscribe the cores), and ~1.3x faster only on an idle machine.
    },
}


def ppo_config(preset="paper", **overrides):
    """A PPOConfig from preset `preset` ("paper" or "fast") with `overrides` on top.

    Raises ConfigError for an unknown preset or an unknown key.
    """
    if preset not in PRESETS:
        raise ConfigError(f"PPOConfig: unknown preset {preset!r}; known presets: {', '.join(PRESETS)}")
    return from_dict(PPOConfig, {**PRESETS[preset], **overrides})
