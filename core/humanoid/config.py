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
    level_feet: bool | str = False
    """True: the reference rolls each foot about its bone so that its sole faces the floor as
    squarely as the bone's direction allows, in every frame, about the roll the foot has where
    it stands (core.mocap.foot_roll.level_rolls; feet with three hinges), and the foot boxes
    are built on those soles. Mocap loses a foot's roll: 05_06's right foot's spreads 44
    degrees over the frames it stands in, so a box built in one of them stood on its edge in
    the others. False: the file's roll (turned-over feet rolled back only), as jobs before
    this setting were built. "auto": only the feet whose roll wanders where they stand
    (core.mocap.foot_roll.wandering_feet: more than 40 degrees between the 10th and 90th
    percentile; of the bench's clips only 05_06's right foot)."""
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
    """MuJoCo's constraint solver: 'newton' (its default), 'pgs' or 'cg'. New imitation jobs
    take PGS (core.training.IMITATION_HUMANOID_DEFAULTS: 1.1-1.3x the samples in the same
    minutes and MPJPE as good or better, 10 pairs); dual jobs and saved jobs keep Newton (a
    control policy is trained for its physics). On the dual job's humanoid (nv 66, 2-3
    contacts) PGS stepped 1.27x as fast as Newton, its qpos 3e-5 off after 15 substeps; CG was
    no faster (session 21, raw mj_step on 160 states of a policy run)."""
    solver_iterations: int = 100
    """The most iterations the constraint solver runs per step (MuJoCo's opt.iterations; 100 is
    its default). A humanoid on the floor has few constraint rows (05_06 under a trained
    policy: 1.2 contacts, 5 rows), and PGS at MuJoCo's tolerance of 1e-8 spends 57-70
    iterations on them: with 20 a 300 Hz policy step takes 318 us against 392 while the
    policy plays 05_06 the same (68.6 against 68.5 mm world MPJPE, every iteration count from
    5 to 100 within 0.4 mm). New imitation jobs take 20 (core.training.IMITATION_HUMANOID_DEFAULTS);
    dual jobs and saved jobs keep 100."""

    def __post_init__(self):
        if not (isinstance(self.level_feet, bool) or self.level_feet == "auto"):
            raise ConfigError(f"humanoid.level_feet: {self.level_feet!r} is not true, false or \"auto\"")
        if self.solver not in SOLVERS:
            raise ConfigError(f"humanoid.solver: unknown solver {self.solver!r}; choose one of {', '.join(SOLVERS)}")
