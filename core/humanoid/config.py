"""Options of the humanoid builder."""
from dataclasses import dataclass

from ..config_util import ConfigError

SOLVERS = ("newton", "pgs", "cg")
"""MuJoCo's constraint solvers (mjtSolver), by the names of its XML `solver` option."""


@dataclass
class HumanoidConfig:
    """How a skeleton becomes a MuJoCo humanoid."""

    preset: str = "auto"
    """'auto' (the paper's 38-DoF humanoid for CMU/Acclaim skeletons, else 'full'), 'cmu' or 'full'."""
    total_mass_kg: float = 65.0
    """Body mass; geom densities are scaled so the bodies add up to it."""
    min_segment_m: float = 0.08
    """A joint whose whole subtree spans less than this is merged into its parent (fingers, toes)."""
    static_angle_rad: float = 1e-4
    """A joint whose angles never move more than this in the clip is treated as rigid and merged."""
    limit_margin_deg: float = 20.0
    """BVH has no joint limits: a hinge's range is the clip's range widened by this margin."""
    gain_scale: float = 1.0
    """Multiplies every PD gain (kp and kd) of the paper's table."""
    torque_scale: float = 1.0
    """Multiplies every torque limit of the paper's table (core.humanoid.gains)."""
    self_collision: bool = False
    """Mocap often interpenetrates (hands on hips): only body-floor contacts by default."""
    foot_width_m: float = 0.09
    """Width of the box feet."""
    timestep_s: float = 1.0 / 450.0
    """Simulation step (the paper: 450 Hz)."""
    floor_friction: float = 1.0
    """Sliding friction of the floor."""
    floor_timeconst_s: float = 0.02
    """Time constant of the floor contact (MuJoCo solref[0]; 0.02 is MuJoCo's default): how
    soft it is, so how deep a foot sinks under load. At least two simulation steps."""
    floor_decides_contact: bool = False
    """True: the floor's friction and time constant are the contact's (the floor geom has the
    higher MuJoCo priority). False, as jobs before this setting were built: MuJoCo mixes them
    with the body geoms' own (solref 0.02, friction 1): the time constant is the mean of the two
    (so a floor_timeconst_s of 0.01 gave contacts of 0.015) and the friction the larger."""
    solver: str = "newton"
    """MuJoCo's constraint solver: 'newton' (its default), 'pgs' or 'cg'. On the dual job's
    humanoid (nv 66, 2-3 contacts) PGS stepped 1.27x as fast as Newton, its qpos 3e-5 off
    after 15 substeps; CG was no faster (session 21, raw mj_step on 160 states of a policy run).
    Not a default yet: imitation jobs, 10 minutes, one core each, side by side, seed 0
    (bench_quality; success, world / root-relative MPJPE, residual force as % of body weight,
    samples of the best policy), PGS against Newton: 05_06 whole, 82 / 46 mm, 21.9 %, 0.92 M
    against whole, 81 / 47 mm, 17.8 %, 0.82 M; 35_17 whole, 66 / 23 mm, 24.3 %, 1.02 M against
    whole, 69 / 36 mm, 26.9 %, 0.45 M; 90_05 whole, 38 / 20 mm, 13.9 %, 1.28 M against whole,
    39 / 20 mm, 13.9 %, 1.10 M. 1.1-1.2x the samples in the same minutes, world MPJPE better
    at 5 minutes on all three (115 / 79 / 52 mm against 124 / 101 / 65) and the same at 10;
    the residual force mixed. One seed: more seeds and clips before it becomes the default."""

    def __post_init__(self):
        if self.solver not in SOLVERS:
            raise ConfigError(f"humanoid.solver: unknown solver {self.solver!r}; choose one of {', '.join(SOLVERS)}")
