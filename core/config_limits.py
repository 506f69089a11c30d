"""Allowed ranges of every numeric config setting, checked in one place (config_util.from_dict).

A setting typed int or float (or `int | None`, or a tuple of ints) that is not listed here
gets DEFAULT: finite, 0 or more, at most 1e9, which fits counts, rates, weights and
lengths. Settings that may be negative (log stds), must be above 0 (rates, learning rates:
a 0 there divides by zero or learns nothing) or have a natural bound (discount factors)
are listed. The table lives here, not in the dataclasses, so a new setting is checked
without an edit; tests/test_config_sweep.py fails when a default lies outside its range
(then list the setting here).
"""
import dataclasses
import math


@dataclasses.dataclass(frozen=True)
class Range:
    """lo <= value <= hi (lo < value when lo_open); NaN and inf are never allowed."""

    lo: float = 0.0
    hi: float = 1e9
    lo_open: bool = False

    def allows(self, value):
        v = float(value)
        if not math.isfinite(v) or v > self.hi:
            return False
        return v > self.lo if self.lo_open else v >= self.lo

    def describe(self, integer=False):
        fmt = (lambda x: f"{int(x):d}") if integer else (lambda x: f"{x:g}")
        kind = "an integer" if integer else "a number"
        if self.lo_open and self.lo == 0:
            return f"a positive {kind.split()[-1]} (> 0), at most {fmt(self.hi)}"
        return f"{kind} {'>' if self.lo_open else '>='} {fmt(self.lo)} and <= {fmt(self.hi)}"


DEFAULT = Range()
POSITIVE = Range(0.0, 1e9, lo_open=True)
AT_LEAST_1 = Range(1, 1e9)
THREADS = Range(1, 1024)
SEED = Range(0, 2**32 - 1)  # numpy's default_rng refuses negative seeds
LOG_STD = Range(-20.0, 2.0)  # std from 2e-9 to 7.4
LEARNING_RATE = Range(0.0, 10.0, lo_open=True)
NET_WIDTH = Range(1, 65536)
FRACTION = Range(0.0, 1.0)

LIMITS = {
    "Budget": {"samples": AT_LEAST_1, "minutes": Range(0.0, 1e7, lo_open=True), "iterations": AT_LEAST_1,
               "max_minutes": Range(0.0, 1e7, lo_open=True)},
    "EnvConfig": {"num_envs": Range(1, 65536), "num_threads": THREADS, "residual_unit_n": POSITIVE,
                  "residual_log_std": LOG_STD, "residual_log_std_played": LOG_STD,
                  "contact_range_m": Range(0.0, 100.0), "action_scale": POSITIVE,
                  # the control rate divides the simulation rate (substeps = 1 / (timestep * fps))
                  "policy_fps": Range(0.0, 10000.0, lo_open=True), "max_qacc": POSITIVE},
    "PPOConfig": {"seed": SEED, "num_threads": THREADS, "gamma": Range(0.0, 1.0, lo_open=True),
                  "gae_lambda": FRACTION, "clip": Range(0.0, 100.0, lo_open=True), "samples_per_iter": AT_LEAST_1,
                  "minibatch_size": AT_LEAST_1, "epochs": Range(1, 100000), "policy_hidden": NET_WIDTH,
                  "value_hidden": NET_WIDTH, "log_std": LOG_STD, "policy_lr": LEARNING_RATE,
                  "value_lr": LEARNING_RATE, "max_grad_norm": POSITIVE, "obs_clip": POSITIVE},
    "SamplerConfig": {"workers": Range(1, 4096), "cpus_per_worker": THREADS, "max_worker_restarts": Range(0, 1e6)},
    "RepairConfig": {"max_joint_speed_deg_s": POSITIVE, "max_gap_s": POSITIVE},
    "HumanoidConfig": {"total_mass_kg": POSITIVE, "static_angle_rad": Range(0.0, math.pi),
                       "limit_margin_deg": Range(0.0, 360.0), "gain_scale": POSITIVE, "torque_scale": POSITIVE,
                       "foot_width_m": POSITIVE, "solver_iterations": Range(1, 10000),
                       "timestep_s": Range(0.0, 1.0, lo_open=True), "floor_timeconst_s": Range(0.0, 1.0, lo_open=True)},
    "DataConfig": {"fps": Range(0.0, 10000.0, lo_open=True), "past": AT_LEAST_1, "future": AT_LEAST_1,
                   "test_fraction": FRACTION, "split_seed": SEED, "stride": AT_LEAST_1},
    "CVAEConfig": {"enc_hidden": NET_WIDTH, "dec_hidden": NET_WIDTH, "mlp_hidden": NET_WIDTH, "z_dim": NET_WIDTH,
                   "lr": LEARNING_RATE, "batch_size": AT_LEAST_1},
    "ERDConfig": {"hidden": NET_WIDTH, "layers": Range(1, 1000), "lr": LEARNING_RATE, "batch_size": AT_LEAST_1},
    "ACLSTMConfig": {"hidden": NET_WIDTH, "layers": Range(1, 1000), "gt_steps": AT_LEAST_1, "lr": LEARNING_RATE,
                     "batch_size": AT_LEAST_1},
    "KinematicJobConfig": {"seed": SEED, "steps_per_iteration": AT_LEAST_1, "num_threads": THREADS},
    "ImitationEvaluationConfig": {"interval_s": Range(0.0, 1e7), "physics_refine": Range(1, 8)},
    # a day of synthesis per evaluation at most: a typo of a few zeros stops the job, not the machine
    "GaitEvaluationConfig": {"interval_s": Range(0.0, 1e7), "seconds": Range(0.0, 86400.0, lo_open=True),
                             "seed": SEED},
}
"""class name -> {setting: Range}."""


def limit(cls_name, field):
    """The Range of a setting of the config class named `cls_name`."""
    return LIMITS.get(cls_name, {}).get(field, DEFAULT)
