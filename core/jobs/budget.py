"""How long a job trains: samples, minutes of training time, and/or iterations.

Whichever limit is reached first ends the job; the check is made between iterations, so
a job overshoots by at most one iteration. Minutes count training wall time across
resumes (the elapsed time is stored in the checkpoint), not time spent stopped.
`max_minutes` moves the minutes limit for a job that has not yet succeeded (an imitation
job whose evaluations have not played its clip whole): what a slower machine needs to
give in minutes what a faster one gives (`make demo`).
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
    max_minutes: float | None = None
    """With `minutes`: a job that has not succeeded by then (no evaluation has played its clip
    whole) trains on until one does or this many minutes have passed. Needs evaluations: a
    job without them counts as succeeded, and stops at `minutes`."""

    def __post_init__(self):
        if self.samples is None and self.minutes is None and self.iterations is None:
            raise ConfigError("Budget: set samples, minutes or iterations")
        for name in ("samples", "minutes", "iterations"):
            v = getattr(self, name)
            if v is not None and v <= 0:
                raise ConfigError(f"Budget: {name} must be positive, got {v}")
        if self.max_minutes is not None and (self.minutes is None or self.max_minutes < self.minutes):
            raise ConfigError(f"Budget: max_minutes ({self.max_minutes}) needs minutes, and at least as many "
                              f"(minutes: {self.minutes})")

    def minutes_limit(self, succeeded=True):
        """The minutes the job trains to (None: no minutes limit): `minutes`, or `max_minutes`
        while it has not succeeded."""
        return self.minutes if succeeded or self.max_minutes is None else self.max_minutes

    def reached(self, iteration, samples, elapsed_s, succeeded=True):
        """Whether a limit is reached; succeeded: whether the job has succeeded (max_minutes)."""
        minutes = self.minutes_limit(succeeded)
        return ((self.samples is not None and samples >= self.samples)
                or (minutes is not None and elapsed_s >= 60.0 * minutes)
                or (self.iterations is not None and iteration >= self.iterations))

    def eta_s(self, iteration, samples, elapsed_s, succeeded=True):
        """Seconds left at the average rate so far (None before the first iteration)."""
        if iteration <= 0 or elapsed_s <= 0:
            return None
        etas = []
        # to `minutes` first (it may succeed by then); past it, to what it trains on to
        minutes = self.minutes_limit(succeeded or self.minutes is None or elapsed_s < 60.0 * self.minutes)
        if self.samples is not None:
            etas.append((self.samples - samples) / (samples / elapsed_s))
        if minutes is not None:
            etas.append(60.0 * minutes - elapsed_s)
        if self.iterations is not None:
            etas.append((self.iterations - iteration) * elapsed_s / iteration)
        return max(0.0, min(etas))
