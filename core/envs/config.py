"""Settings of the imitation environment and its reward (presets from the paper, DESIGN.md)."""
import dataclasses

from ..config_util import ConfigError, from_dict

RESIDUAL_MODES = ("off", "implicit", "explicit")


@dataclasses.dataclass
class RewardConfig:
    """Weights and kernel sharpness of the imitation reward terms (Sec. 3, public RFC config)."""

    w_pose: float = 0.5
    """Weight of the per-body orientation term."""
    w_vel: float = 0.0
    """Weight of the joint angular velocity term."""
    w_ee: float = 0.3
    """Weight of the root-relative end-effector (feet, hands, head) term."""
    w_root: float = 0.05
    """Weight of the root height and orientation term."""
    w_root_vel: float = 0.1
    """Weight of the root linear and angular velocity term."""
    w_com: float = 0.0
    """Weight of the centre-of-mass term."""
    w_root_xy: float = 0.0
    """Weight of the root's horizontal position term (not in the paper; 0 = drift is not punished)."""
    w_heading: float = 0.0
    """Weight of the heading term (not in the paper; the root term's orientation part saturates
    beyond ~0.3 rad, so a humanoid may turn away from its reference almost for free)."""
    w_foot_vel: float = 0.0
    """Weight of the feet's horizontal world velocity term (not in the paper: its terms are
    blind to a foot that slides on the floor while the root-relative pose is right). Not a
    default: 10 minutes, one core per job, seed 0, side by side with the ballet preset (world /
    root-relative mm, % of body weight, skating with the reference's own): 0.2 gave 05_06
    82 / 44, 13.2 %, 0.37 (0.20) against 78 / 43, 13.9 %, 0.36, and 35_17 70 / 30, 24.0 %, 0.31
    (0.34) against 63 / 27, 24.6 %, 0.31: 05_06's sliding is not what it fixes. With the
    residual force's push capped (residual_max_push) it keeps the feet the cap leans on from
    sliding: core.training.MOTION_SETTINGS "run"."""
    w_foot_height: float = 0.0
    """Weight of the feet's height above the floor term (not in the paper: the end-effector
    term sees the feet from the root, so a foot that shuffles low under a low root costs it
    nothing; core.envs.rewards.foot_height_term). Not a default. On the bundled synthesizer
    (session 24: 0.2, warm-started from the shipped policy, 70 minutes beside a control arm,
    seeds 0-4 x 600 s): skating 0.420 against the control's 0.433 m/s, right-foot stance 64.8
    against 63.5 % (the shipped policy's 64.4: the term did not move it), 4 run-start falls of
    40 against 6 (models/cmu_locomotion/README.md). On 05_06 (10 minutes, one core per job, side
    by side, seed 1): 67 / 41 mm, 13.6 % against 73 / 39 mm, 14.2 %, the left foot down in 19 % of
    the frames against 46 (the dancer's 15), but skating 0.44 against 0.34 m/s (docs/quality-history.md)."""
    w_residual: float = 0.05
    """Weight of the residual-force regularizer (ignored when the residual mode is off)."""
    k_pose: float = 2.0
    """exp(-k * sum of squared quaternion-difference angles, rad^2)."""
    k_vel: float = 0.005
    """exp(-k * squared joint velocity error, (rad/s)^2)."""
    k_ee: float = 20.0
    """exp(-k * sum of squared end-effector errors, m^2)."""
    k_root: float = 300.0
    """exp(-k * (height error^2 + 0.1 * orientation angle^2))."""
    k_root_vel: float = 1.0
    """exp(-k * (linear velocity error^2 + 0.1 * angular velocity error^2))."""
    k_com: float = 100.0
    """exp(-k * squared centre-of-mass error, m^2)."""
    k_root_xy: float = 10.0
    """exp(-k * squared horizontal root position error, m^2): 0.9 at 0.1 m, 0.4 at 0.3 m."""
    k_heading: float = 2.0
    """exp(-k * squared heading (yaw) error, rad^2): 0.6 at 0.5 rad, 0.14 at 1 rad."""
    k_foot_vel: float = 4.0
    """Per foot exp(-k * squared horizontal velocity error, (m/s)^2), averaged over the feet:
    0.70 at 0.3 m/s, 0.37 at 0.5 m/s, 0.02 at 1 m/s."""
    k_foot_height: float = 600.0
    """Per foot exp(-k * squared height error, m^2), averaged over the feet: 0.94 at 1 cm,
    0.79 at 2 cm, 0.22 at 5 cm (a walk's swing foot rises 5-10 cm)."""
    k_residual: float = 1.0
    """exp(-k * squared residual action (force in units of the scale, contact point in m))."""
    w_residual_end: float | None = None
    """Residual weight reached after `residual_ramp_steps` (None: w_residual throughout). A
    ramp lets a policy learn the clip with the residual force's help first, then pushes it to
    carry more of the motion on its own muscles. Not a default: 0.15 -> 0.45 over 20,000 steps,
    10 minutes on one core, seed 0, side by side with the constant 0.15 (success or the frame
    left at, world MPJPE, % of body weight): 90_05 60 mm, 12 % against 36 mm, 27 %; 35_17 70 mm,
    39 % against 101 mm, 43 %; but 05_06 left the clip at frame 117 (125 mm, 13 %) where the
    constant weight plays it whole (65 mm, 24 %)."""
    residual_ramp_steps: int = 40_000
    """Environment steps (of one worker's batch of envs, as env.feedback_fade_steps) over which
    the residual weight goes linearly from w_residual to w_residual_end."""

    w_residual_max: float | None = None
    """Highest weight of an evaluation-driven curriculum (None: off; core.jobs.curriculum):
    from w_residual, each evaluation that plays the clip whole on more than `residual_target`
    of body weight in residual force raises the weight by `residual_step`, each other one
    lowers it by as much. Needs the job's evaluations. New imitation jobs get 0.45
    (core.training.IMITATION_RESIDUAL_MAX)."""
    residual_step: float = 0.05
    """How far one evaluation moves the curriculum's weight."""
    residual_target: float = 0.15
    """The curriculum raises the weight only while the residual force carries more than this
    fraction of body weight (issue 13's 15 %); at or under it the weight comes back down."""

    def __post_init__(self):
        if self.w_residual_max is not None:
            if self.w_residual_end is not None:
                raise ConfigError("reward.w_residual_max and reward.w_residual_end are two ways to move the "
                                  "residual weight: set one")
            if not self.w_residual <= self.w_residual_max:
                raise ConfigError(f"reward.w_residual_max ({self.w_residual_max}) must be at least "
                                  f"reward.w_residual ({self.w_residual})")
            if not self.residual_step > 0:
                raise ConfigError(f"reward.residual_step must be > 0, got {self.residual_step}")
            if not 0 <= self.residual_target <= 1:
                raise ConfigError(f"reward.residual_target is a fraction of body weight (0 to 1), got "
                                  f"{self.residual_target}")

    def residual_weight(self, steps_taken):
        """The residual term's weight after `steps_taken` steps of the env (see w_residual_end)."""
        if self.w_residual_end is None:
            return self.w_residual
        done = min(1.0, steps_taken / max(self.residual_ramp_steps, 1))
        return self.w_residual + (self.w_residual_end - self.w_residual) * done


REWARD_PRESETS = {
    # The paper's ballet weights plus the root's horizontal position (ours): without it the
    # reward is blind to where the dancer is, and a 10-minute 05_06 policy drifted 2 m
    # sideways (world MPJPE 1026 mm; 484 mm with this term and env.observe_target).
    #
    # Its residual regularizer is the dual preset's (k 0.1, weight 0.15), not the paper's (k 1,
    # 0.05): exp(-|f / 100 N|^2) is ~0 from 200 N up, so above that residual force was free and
    # 10-minute policies leaned on it for a third of body weight. Measured at 300 k samples,
    # seed 0 (bench/bench_quality.py, frames tracked from frame 0 / world mm / % body weight):
    # 05_06 71 f, 145 mm, 17 % against 51 f, 127 mm, 26 %; 35_17 38 f, 123 mm, 36 % against
    # 36 f, 136 mm, 42 %; 02_01 plays whole at 100 k samples, 91 mm, 15 % against 120 k,
    # 73 mm, 18 %. Weight 0.3 cut residual force further (05_06 10 %) but tracked less (49 f).
    # At 1.2 M samples (session 9, side by side), 0.3 against 0.15: 05_06 114 f, 132 mm, 16 %
    # against 120 f, 112 mm, 32 %; 35_17 whole in both, 80 mm, 33 % against 81 mm, 46 %. Half
    # the residual force for a little tracking: 0.15 stays (a clip that plays whole comes first).
    #
    # k_root_xy 100 (session 14; 10 before, the term's default): exp(-10 d^2) is 0.90 at 10 cm
    # off the mark, so the policies drifted 36-55 mm on average (the body's mean horizontal
    # offset at 10 min, the largest part of world MPJPE beyond the root-relative one on 05_13,
    # 90_05, 35_17 and the Bandai walk). At 100, 0.78 at 5 cm. 10 minutes on one core, seed 0,
    # the best policy (world / root-relative mm, residual % of body weight), against the
    # defaults of the same session and of session 13: Bandai walk 58 / 36, 14.1 % against
    # 70 / 38, 13.0 and 63 / 39, 13.8; 05_13 60 / 49, 12.6 % against 67 / 45, 12.9 and 71 / 45,
    # 12.3; 90_05 44 / 23, 13.5 % against 54 / 26, 15.0; 05_06 76 / 38, 18.1 % against
    # 80 / 39, 15.8 and 90 / 42, 14.1; 02_01 26 / 10, 13.0 % against 31 / 8, 13.0; 35_17 49 / 18,
    # 55 % against 53 / 20, 46 and 99 / 60, 37. Less world error on every clip, the residual
    # force mixed (more on 05_06 and the run).
    "ballet": dict(w_root_xy=0.1, k_root_xy=100.0, w_residual=0.15, k_residual=0.1),
    "ballet-paper": {},
    # Dual-policy control (ours, measured on Bandai locomotion): the paper's weights plus the
    # forecast's path on the floor and its heading (without them the humanoid lagged 0.6 m
    # behind the forecasts at half their speed and turned left ~1 rad/s whatever they did),
    # and a residual regularizer that does not saturate (exp(-1 |f / 100 N|^2) is ~0 at body
    # weight, so it told the policy nothing). k 0.1 (0.59 at 230 N) with weight 0.15: trained
    # on 2.1 M samples from one policy, it pushed 250 N where k 0.02 / 0.1 pushed 313 N, with
    # the same falls (1 in 5 x 600 s) and a little less turning.
    "dual": dict(w_root_xy=0.1, w_heading=0.1, w_residual=0.15, k_residual=0.1),
    "acrobatics": dict(w_pose=0.3, w_vel=0.1, w_ee=0.45, w_root=0.0, w_root_vel=0.0, w_com=0.1, w_residual=0.05,
                       k_vel=0.005, k_ee=5.0, k_com=100.0),
}


def reward_config(preset="ballet", **overrides):
    """A reward preset with overrides; unknown preset or keys raise ConfigError."""
    if preset not in REWARD_PRESETS:
        raise ConfigError(f"unknown reward preset {preset!r}; choose one of {', '.join(REWARD_PRESETS)}")
    return from_dict(RewardConfig, {**REWARD_PRESETS[preset], **overrides}, "reward")


@dataclasses.dataclass
class EnvConfig:
    """The motion-imitation environment."""

    num_envs: int = 32
    """Environments stepped together (32 spreads the per-step Python cost: bench_throughput)."""
    num_threads: int = 2
    """Threads stepping MuJoCo (mj_step releases the GIL)."""
    residual_mode: str = "implicit"
    """'off' (DeepMimic baseline), 'implicit' (6-D root wrench, Eq. 4-5), 'explicit' (per-body forces, Eq. 2-3)."""
    residual_scale: float = 0.0
    """Newtons (and N m) per unit of residual action; 0 = the humanoid's body weight (m g), so
    that one unit holds the body up. The paper uses 100 (then holding the body up needs an
    action of ~6, which PPO's fixed-std steps take hundreds of iterations to reach). The
    scale only parametrizes the action: the regularizer measures forces in residual_unit_n."""
    residual_unit_n: float = 100.0
    """The residual regularizer exp(-k |f / unit|^2) measures forces in this unit (the paper's 100 N)."""
    explicit_bodies: tuple = ()
    """Bodies that get an explicit residual force; empty = the pelvis and both feet."""
    residual_log_std: float | None = None
    """Fixed log std of the residual-force action dimensions (None: the PPO log_std, -2.3 in
    the paper, i.e. 10 N of exploration against ~640 N of body weight)."""
    residual_log_std_played: float | None = None
    """The residual-force dimensions' log std from the first evaluation that plays the clip
    whole on (None: residual_log_std throughout; core.jobs.curriculum): explore the residual
    force widely until the policy gets through the clip's hard part, then as narrowly as this."""
    implicit_yaw_torque: bool = True
    """Implicit mode: the root wrench includes a torque about the vertical axis (the paper's
    6-D eta_r). False drops it: a Bandai dual policy used it to turn ~1.4 rad/s whatever its
    forecasts did, and without it played back at -0.2 rad/s (not trained that way). New dual
    jobs default to False (core.synthesis.job.DUAL_IMPLICIT_YAW_TORQUE)."""
    heading_axis: str = "x"
    """The root-frame axis whose yaw is the heading (observations, rewards and the implicit
    residual force are in the heading frame): 'x' the root's x axis (the paper's); 'auto' the
    humanoid's heading_axis, one that stays horizontal (y for a BVH root whose x points up the
    spine, as Bandai's). On Bandai, x's yaw follows the direction the spine leans (~4 rad/s of
    jitter), so the "heading" frame is in effect a lean frame; trained from scratch at equal
    samples (650 k, dual policy), x reached 189-frame episodes and auto 56, so x stays the
    default."""
    residual_max_lift: float | None = None
    """Implicit mode: the residual force's upward component is cut to at most this fraction of
    body weight (None: no cap). Unbounded, a running policy learned to hover: in synthesis it
    had no foot on the floor in 72 % of its frames (the data's runs: ~30 %), held up by 432 N
    of residual force (two thirds of its weight). The regularizer still sees the whole action."""
    residual_max_push: float | None = None
    """Implicit mode: the residual force's horizontal part is cut to at most this fraction of
    body weight in magnitude (None: no cap). With the lift capped, a run's residual force is
    mostly horizontal (35_17's 10-minute policy: 126 N of its 146 N mean, more across the way
    it runs than along it): it steers and balances where the feet should. The regularizer
    still sees the whole action. Not a default: 0.1 on 35_17 (session 24, 10 minutes, one core
    per job, side by side, seed 1) played whole at 66 / 33 mm on 14.8 % of body weight against
    65 / 27 mm on 24.4 %, but its feet slid (skating 0.58 against 0.34 m/s, the reference's
    0.34; corner slip 0.22 against 0.05): the push moved from the residual force to the feet.
    With w_foot_vel 0.2 the feet stop sliding: a job's `"motion": "run"`
    (core.training.MOTION_SETTINGS, the panel's Motion Kind "Running")."""
    contact_range_m: float = 0.3
    """Explicit mode: a contact point lies within this distance of its body's origin (per axis)."""
    action_base: str = "reference"
    """PD targets = base + scale * action; 'reference': base is the reference pose of the next
    frame (a residual policy, learns much faster on small budgets); 'fixed': the middle of the
    clip's range of each joint, as in the paper's Sec. 3."""
    action_scale: float = 0.5
    """Radians of PD target per unit of action (with 'fixed' base: half the joint's clip range at least)."""
    policy_fps: float = 30.0
    """Control rate; the simulation substeps timestep * policy_fps times per action."""
    observe_target: bool = True
    """Add the reference frame the policy steps to, seen from the humanoid (hinge angles,
    root height, root offset and heading), to the observation (core/envs/imitation.py). The
    dual-policy env always observes its forecast."""
    init_noise: float = 0.02
    """Std of the Gaussian noise on joint angles (rad) and velocities at episode start."""
    fall_margin_m: float = 0.1
    """A fall: the root drops below the clip's lowest root height minus this."""
    max_tracking_error_m: float = 0.0
    """End an episode, as a fall, when the mean over bodies of the distance between the
    humanoid's and the reference's body positions (world, m) exceeds this; 0: only falls
    end it. Samples are then spent near the motion instead of on recoveries far from it."""
    feedback_base_hz: float = 0.0
    """Implicit mode: a feedback base under the policy's residual wrench, a PD pull of the
    root toward the reference's next frame (position and orientation) with this natural
    frequency (critically damped; 0: none), so the first iterations already follow the clip.
    It fades out over feedback_fade_steps and is never part of an evaluation or a bake."""
    feedback_fade_steps: int = 20_000
    """Policy steps of each environment over which the feedback base fades linearly from full
    to none (x env.num_envs = training samples: 640 k with 32 envs)."""
    adaptive_start: float = 0.0
    """Share of episodes that start shortly before a frame where recent episodes failed
    (drawn in proportion to the failures per frame, fading over ~500 failures), the rest at
    a uniform random frame; 0: all uniform (the paper's). In a dual job: the share that start
    from the simulated past a recently failed segment was forecast from (the last 128,
    core.synthesis.dual_env), the rest from a random training clip's frame."""
    adaptive_start_lead_s: float = 0.5
    """An adaptive start is this many seconds before the failure frame it was drawn for (so
    the policy practises the way into the hard part, not only the part itself). In a dual job:
    a failure this soon after its segment began is charged to the segment before."""
    reference_past_above_m_s: float | None = None
    """Dual jobs: forecast a segment from the reference just tracked (its last p frames,
    placed at the humanoid) instead of the simulated past, when the simulated past's mean root
    speed is above this (m/s; None: always the simulated past, the paper's Alg. 1). The CVAE
    learned from mocap pasts; a simulated run (crouched, on a quarter to a half of body weight
    in residual force) is not one, and the forecasts from it were lost within 0.2-0.4 s of
    their start. On the runs candidate's weights (phase 2f; models/cmu_locomotion's lineage),
    13 run starts x 15 s: 16 falls, 3 runs without one, running 37 % of the time; with 1.6 m/s,
    7 falls, 7 without, running 75 % (with 2.2 m/s: 12 falls, 4 without); the walks the same
    to the frame. Trained with it (the candidate's phase 2f), a run start ran 158 s of a 600 s
    synthesis, against 24 s. Every segment forecast from its reference (0 m/s) slowed the
    walks to 0.70-1.12 m/s from 1.05-1.14: a walking humanoid's pose at a segment's end is not
    its reference's, and the forecast continues the reference's."""
    max_episode_frames: int = 0
    """Truncate episodes after this many policy steps (0: at the end of the clip)."""
    max_qacc: float = 1e6
    """An acceleration above this (or any NaN) counts as a simulation blow-up and ends the episode."""
    canonical_tilt: bool = False
    """Observe the root's tilt (its orientation relative to its heading) as the quaternion with
    w >= 0. A quaternion and its negative are one rotation, and which of the two the observation
    held depended on which way the character faced (the heading quaternion flips sign as the yaw
    crosses 180 degrees) and on how far it had turned since it started: trained facing the
    data's way, a policy met observations it had never seen when it faced the other way. The
    shipped synthesizer fell 134 times in 10 x 600 s, all but one of the falls (seeds 0-5)
    facing more than 90 degrees from the data's way; the same weights with this: 0
    (models/cmu_locomotion/README.md). New jobs set it (core.training, core.synthesis.job);
    False is how saved jobs were trained."""

    def __post_init__(self):
        if self.residual_mode not in RESIDUAL_MODES:
            raise ConfigError(f"env.residual_mode {self.residual_mode!r}: choose one of {', '.join(RESIDUAL_MODES)}")
        if self.heading_axis not in ("auto", "x"):
            raise ConfigError(f"env.heading_axis {self.heading_axis!r}: choose 'auto' or 'x'")
        if self.action_base not in ("reference", "fixed"):
            raise ConfigError(f"env.action_base {self.action_base!r}: choose 'reference' or 'fixed'")
        for cap in ("residual_max_lift", "residual_max_push"):
            value = getattr(self, cap)
            if value is None:
                continue
            if self.residual_mode != "implicit":
                raise ConfigError(f"env.{cap} caps the implicit root force: it needs env.residual_mode 'implicit'")
            if not value >= 0:
                raise ConfigError(f"env.{cap} is a fraction of body weight (>= 0), got {value!r}")
        if self.num_envs < 1 or self.num_threads < 1:
            raise ConfigError("env.num_envs and env.num_threads must be >= 1")
