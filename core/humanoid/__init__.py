"""The MuJoCo humanoid of a mocap skeleton.

    hum = build(clip)                 # Humanoid: .model, .spec, .plan, .preset
    hum.summary()                     # nq, nv, nu, nbody, mass_kg, height_m
    hum.to_xml()                      # MJCF text that loads in plain MuJoCo
"""
from dataclasses import dataclass

import mujoco
import numpy as np

from ..errors import NotAHumanoidError
from .builder import ROOT_JOINT, build_spec, standing_height
from .config import HumanoidConfig
from .plan import BodyPlan

__all__ = ["build", "Humanoid", "HumanoidConfig", "BodyPlan", "NotAHumanoidError"]
END_EFFECTOR_ROLES = ("foot", "hand", "head")


@dataclass
class Humanoid:
    """A compiled humanoid and how its bodies map to the clip's joints."""

    spec: mujoco.MjSpec
    model: mujoco.MjModel
    plan: list
    preset: str
    height_m: float

    @property
    def body_ids(self):
        """(bodies,) MuJoCo body id of each plan entry."""
        return np.array([self.model.body(p.name).id for p in self.plan])

    @property
    def source_joints(self):
        """(bodies,) index of the clip joint each body stands for."""
        return np.array([p.joint for p in self.plan])

    @property
    def hinge_qpos(self):
        """Per body, the qpos addresses of its hinges (composition order)."""
        return [np.array([self.model.joint(n).qposadr[0] for n in p.hinge_names], dtype=int) for p in self.plan]

    @property
    def end_effectors(self):
        """Plan indices of the feet, hands and head."""
        return [i for i, p in enumerate(self.plan) if p.role in END_EFFECTOR_ROLES]

    @property
    def heading_axis(self):
        """(3,) the root-frame axis whose yaw is the humanoid's heading: x, unless x is the
        body's up (a BVH root like Bandai's, whose x points up the spine), then y.

        The up direction is the root-to-head vector in the rest pose (all angles zero). The
        yaw of an axis near the vertical is ill-conditioned: a few degrees of sway swing it by
        tens of degrees (env.heading_axis 'auto' uses this axis; 'x' is the default)."""
        rest = self.rest_positions
        top = [i for i, p in enumerate(self.plan) if p.role in ("head", "neck")]
        tip = top[0] if top else int(np.argmax(rest[:, 2]))
        up_axis = int(np.argmax(np.abs(rest[tip])))
        return np.eye(3)[1 if up_axis == 0 else 0]

    @property
    def rest_positions(self):
        """(bodies, 3) each plan body's position in the rest pose (qpos0: all hinge angles
        zero) relative to the root, in the root's frame, metres (the builder's root stands
        unrotated at rest, so this frame is the world's)."""
        data = mujoco.MjData(self.model)
        mujoco.mj_kinematics(self.model, data)
        ids = self.body_ids
        root_mat = data.xmat[ids[0]].reshape(3, 3)
        return (data.xpos[ids] - data.xpos[ids[0]]) @ root_mat

    @property
    def mass_kg(self):
        return float(self.model.body_mass.sum())

    def to_xml(self):
        return self.spec.to_xml()

    # Pickling (Ray ships the training environments' recipe to its workers): an MjSpec does
    # not pickle, so it travels as its MJCF text and is parsed again; the compiled model
    # (which pickles) travels as it is, so the copy simulates exactly like the original.
    def __getstate__(self):
        state = dict(self.__dict__)
        state["spec"] = self.spec.to_xml()
        return state

    def __setstate__(self, state):
        state = dict(state)
        state["spec"] = mujoco.MjSpec.from_string(state["spec"])
        self.__dict__.update(state)

    def summary(self):
        m = self.model
        return {
            "preset": self.preset, "nq": int(m.nq), "nv": int(m.nv), "nu": int(m.nu), "nbody": int(m.nbody),
            "hinges": int(m.njnt - 1), "mass_kg": round(self.mass_kg, 3), "height_m": round(self.height_m, 4),
            "timestep_s": float(m.opt.timestep),
            "bodies": [{"name": p.name, "role": p.role, "hinges": len(p.hinge_names),
                        "merged": len(p.members) - 1} for p in self.plan],
        }


def build(clip, config=None, **overrides):
    """Build the humanoid of a clip (metres, z up); keyword overrides set HumanoidConfig fields."""
    config = config or HumanoidConfig()
    for k, v in overrides.items():
        if not hasattr(config, k):
            raise TypeError(f"unknown humanoid option {k!r}")
        setattr(config, k, v)
    spec, plan, preset = build_spec(clip, config)
    hum = Humanoid(spec=spec, model=spec.compile(), plan=plan, preset=preset, height_m=standing_height(clip))
    fit_limits_to_clip(hum, clip, np.deg2rad(config.limit_margin_deg))
    return hum


def fit_limits_to_clip(hum, clip, margin):
    """Widen each hinge's range (and its actuator's ctrlrange) to hold the clip's own angles.

    ASF limits are anatomical guesses that CMU's own takes break (05_06's clavicles and
    humeri leave them); a reference outside the limits makes the constraint solver fight the
    PD controller and the simulation blow up.
    """
    from ..reference import clip_qpos

    fit_limits_to_qpos(hum, [clip_qpos(clip, hum)], margin)


def fit_limits_to_qpos(hum, qpos_list, margin):
    """Widen each hinge's range (and ctrlrange) to hold the angles of every (F, nq) qpos in
    `qpos_list` with `margin` radians to spare; recompiles hum.model if anything changed."""
    changed = False
    for body, adr in zip(hum.plan, hum.hinge_qpos):
        for name, a in zip(body.hinge_names, adr):
            joint = hum.spec.joint(name)
            lo = min(float(q[:, a].min()) for q in qpos_list) - margin
            hi = max(float(q[:, a].max()) for q in qpos_list) + margin
            rng = np.array(joint.range, dtype=float)
            new = np.array([min(rng[0], lo), max(rng[1], hi)])
            if not np.allclose(new, rng):
                joint.range = new
                hum.spec.actuator(name).ctrlrange = new
                changed = True
    if changed:
        hum.model = hum.spec.compile()


def scale_torque_limits(hum, scale):
    """Multiply every actuator's torque limit (N m) by `scale`, in the spec and the model (in
    place; a humanoid built elsewhere, e.g. a kinematic model's, given a dual job's
    torque_scale); scale 1: nothing changes."""
    if scale == 1.0:
        return hum
    for act in hum.spec.actuators:
        act.forcerange = np.asarray(act.forcerange, dtype=float) * scale
    hum.model.actuator_forcerange[:] *= scale
    return hum
