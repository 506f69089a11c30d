"""Build the MuJoCo humanoid of a clip with mujoco.MjSpec (no XML strings)."""
import mujoco
import numpy as np

from .config import HumanoidConfig
from .gains import gains
from .geometry import capsules, foot_box
from .plan import make_plan

BODY_CONTYPE, FLOOR_CONTYPE = 2, 1
ROOT_JOINT = "root"


def _floor(spec, friction, timeconst, decides=False):
    floor = spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05])
    floor.contype, floor.conaffinity = FLOOR_CONTYPE, BODY_CONTYPE
    floor.priority = 1 if decides else 0  # a higher priority geom's contact parameters are used as they are
    floor.friction = [friction, 0.005, 0.0001]
    floor.solref = [timeconst, 1.0]
    floor.rgba = [0.8, 0.8, 0.8, 1]
    spec.worldbody.add_light(pos=[0, 0, 4], dir=[0, 0, -1])


def _add_geoms(body, skel, rest, plan, rot0, height, config):
    affinity = FLOOR_CONTYPE | (BODY_CONTYPE if config.self_collision else 0)
    geoms = []
    if plan.role == "foot":
        centre, quat, half = foot_box(skel, rest, plan, rot0[plan.joint], height, config.foot_width_m)
        geoms.append(body.add_geom(name=f"{plan.name}_box", type=mujoco.mjtGeom.mjGEOM_BOX, pos=centre, quat=quat, size=half))
    else:
        for k, (a, b, r) in enumerate(capsules(skel, rest, plan, height)):
            if np.linalg.norm(b - a) < 1e-6:
                g = body.add_geom(name=f"{plan.name}_g{k}", type=mujoco.mjtGeom.mjGEOM_SPHERE, pos=a, size=[r, 0, 0])
            else:
                g = body.add_geom(name=f"{plan.name}_g{k}", type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[r, 0, 0])
                g.fromto = np.concatenate([a, b])
            geoms.append(g)
    for g in geoms:
        g.contype, g.conaffinity = BODY_CONTYPE, affinity
        g.rgba = [0.75, 0.6, 0.45, 1]
        g.condim = 3
    return geoms


def standing_height(clip, samples=30):
    """Tallest vertical extent of the figure over a few frames (a crouch in frame 0 is not the height)."""
    from ..mocap.convert import sample_frames
    return max(clip.height_m(int(f)) for f in sample_frames(clip.frames, samples))


def flat_foot_rotations(clip, plan, samples=60):
    """(joints, 3, 3) world rotation of each joint in the sampled frame where that joint is
    lowest: where a foot is flat on the floor (its ankle is highest at a toe-off), whatever the
    first frame shows. From the first frame, a CMU walk (35_01) starting at the left foot's
    toe-off got a left sole 15 cm deep and 9 cm long against the right's 7 cm and 18 cm, and
    its data stood on the left foot 73 % of the time and on the right 19 %. The plan's feet
    are repaired as the reference's are (core.mocap.foot_roll.plan_transforms: rolled back
    where the file turns them over, else a sole is built on the top of the foot; levelled
    where HumanoidConfig.level_feet asks)."""
    from ..mocap.convert import sample_frames, subclip
    from ..mocap.foot_roll import plan_transforms

    frames = sample_frames(clip.frames, samples)
    rot, pos, _ = plan_transforms(subclip(clip, frames), plan)
    lowest = np.argmin(pos[..., 2], axis=0)
    return rot[lowest, np.arange(rot.shape[1])]


def build_spec(clip, config=None):
    """(MjSpec, plan, preset name) for a clip in metres, z up. Raises NotAHumanoidError."""
    config = config or HumanoidConfig()
    plans, preset = make_plan(clip, config)
    skel = clip.skeleton
    rest = skel.rest_positions()
    from ..mocap.convert import subclip
    pos0 = subclip(clip, [0]).global_transforms()[1]
    rot0 = flat_foot_rotations(clip, plans)
    height = standing_height(clip)

    spec = mujoco.MjSpec()
    spec.modelname = "rfc_humanoid"
    spec.option.timestep = config.timestep_s
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.solver = getattr(mujoco.mjtSolver, f"mjSOL_{config.solver.upper()}")
    spec.option.iterations = config.solver_iterations
    spec.compiler.degree = False
    _floor(spec, config.floor_friction, config.floor_timeconst_s, config.floor_decides_contact)

    bodies, all_geoms = [], []
    for plan in plans:
        parent = spec.worldbody if plan.parent < 0 else bodies[plan.parent]
        pos = pos0[0][plan.joint] if plan.parent < 0 else plan.pos
        body = parent.add_body(name=plan.name, pos=pos)
        bodies.append(body)
        if plan.parent < 0:
            body.add_freejoint(name=ROOT_JOINT)
        kp, kd, torque = gains(plan.role, config.gain_scale, config.torque_scale)
        for k, (axis, name) in enumerate(zip(plan.hinge_axes, plan.hinge_names)):
            jnt = body.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_HINGE, axis=axis)
            jnt.armature = 0.01
            if plan.hinge_limits is not None:
                jnt.range = plan.hinge_limits[k]
                jnt.limited = mujoco.mjtLimited.mjLIMITED_TRUE
            act = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
            act.set_to_position(kp=kp, kv=kd)
            if plan.hinge_limits is not None:
                act.ctrlrange = plan.hinge_limits[k]
                act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
            act.forcerange = [-torque, torque]
            act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        all_geoms += _add_geoms(body, skel, rest, plan, rot0, height, config)

    # Densities of water, then one scale so the body weighs what the config says.
    for g in all_geoms:
        g.density = 1000.0
    total = float(spec.compile().body_mass.sum())
    for g in all_geoms:
        g.density = 1000.0 * config.total_mass_kg / total
    return spec, plans, preset
