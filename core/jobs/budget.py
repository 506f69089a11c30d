"""How long a job trains: samples, minutes of training time, and/or iterations.

Whichever limit is reached first ends the job; the check is made between iterations, so
a job overshoots by at most one iteration. Minutes count training wall time across
resumes (the elapsed time is stored in the checkpoint), not time spent stopped.
"""
import dataclasses

from ..config_util import ConfigError


@dataclasses.dataclass(frozen=True)
class Budget:
    """At least one limit must be set."""

    samples: int | None = None
    """Stop once this many environment steps have been collected."""
    minutes: float | None = None
    """Stop once this many minutes of training wall time have passed (across resumes)."""
    iterations: int | None = None
    """Stop after this many PPO iterations (the paper trains up to 2000)."""

    def __post_init__(self):
        if self.samples is None and self.minutes is None and self.iterations is None:
            raise ConfigError("Budget: set samples, minutes or iterations")
        for name in ("samples", "minutes", "iterations"):
            v = getattr(self, name)
            if v is not None and v <= 0:
                raise ConfigError(f"Budget: {name} must be positive, got {v}")

    def reached(self, iteration, samples, elapsed_s):
        return ((self.samples is not None and samples >= self.samples)
                or (self.minutes is not None and elapsed_s >= 60.0 * self.minutes)
                or (self.iterations is not None and iteration >= self.iterations))

    def eta_s(self, iteration, samples, elapsed_s):
        """Seconds left at the average rate so far (None before the first iteration)."""
        if iteration <= 0 or elapsed_s <= 0:
            return None
        etas = []
        if self.samples is not None:
            etas.append((self.samples - samples) / (samples / elapsed_s))
        if self.minutes is not None:
            etas.append(60.0 * self.minutes - elapsed_s)
        if self.iterations is not None:
            etas.append((self.iterations - iteration) * elapsed_s / iteration)
        return max(0.0, min(etas))
