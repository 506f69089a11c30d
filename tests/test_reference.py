"""Reference trajectories: exact kinematic replay, floor placement, smooth velocities."""
import mujoco
import numpy as np
import pytest

from core.humanoid import build
from core.mocap import load
from core.reference import Reference, hinge_angles, make_reference
from core.rotations import chain_matrix
from conftest import mocap

EXACT_CASES = [
    ("cmu/amc/05_06.amc", "cmu/asf/08.asf"),       # another subject's AMC on subject 08, as the paper does
    ("cmu/amc/01_01.amc", "cmu/asf/01.asf"),
    ("cmu/bvh/01_01.bvh", None),                   # cgspeed names, zero-length LHipJoint
    ("bandai/dataset-2_normal/dataset-2_run_normal_001.bvh", None),  # 6-channel joints, static joint_Root
    ("robust/bvh_python/test_freebvh.bvh", None),  # Mixamo names
    ("robust/pybvh/bvh_test1.bvh", None),          # Z up, mixed Euler orders
    ("robust/makehuman/walk1.bvh", None),          # legs on their own Hips branch
]


def _replay_error(clip, hum, ref):
    """(frames, bodies) distance between MuJoCo's bodies replaying ref.qpos and the parser's joints."""
    model, data = hum.model, mujoco.MjData(hum.model)
    sampled = clip.resample(ref.fps)
    target = sampled.joint_positions()[:, hum.source_joints] + np.array([0, 0, ref.z_shift_m])
    err = np.empty(target.shape[:2])
    for t in range(ref.frames):
        data.qpos[:] = ref.qpos[t]
        mujoco.mj_kinematics(model, data)
        err[t] = np.linalg.norm(data.xpos[hum.body_ids] - target[t], axis=1)
    return err


@pytest.mark.parametrize("rel,asf", EXACT_CASES, ids=[c[0].split("/")[-1] for c in EXACT_CASES])
def test_kinematic_replay_puts_every_kept_joint_within_1mm(rel, asf):
    clip = load(mocap(rel), asf=asf and mocap(asf))
    hum = build(clip, preset="full")
    ref = make_reference(clip, hum)
    assert _replay_error(clip, hum, ref).max() < 1e-3
    assert np.allclose(ref.body_pos[:, 0], ref.qpos[:, :3])


def test_paper_preset_keeps_the_legs_exact_and_the_rest_close():
    clip = load(mocap("cmu/amc/05_06.amc"), asf=mocap("cmu/asf/08.asf"))
    hum = build(clip, preset="cmu")
    err = _replay_error(clip, hum, make_reference(clip, hum))
    names = [p.name for p in hum.plan]
    legs = [names.index(n) for n in ("lfemur", "ltibia", "lfoot", "rfemur", "rtibia", "rfoot")]
    assert err[:, legs].max() < 1e-3
    # Lower back, thorax, upper neck, wrists and toes lose their DoFs in the 38-DoF humanoid.
    assert err.mean() < 0.05


def _lowest_foot_heights(hum, ref):
    """(F,) the lowest point of either foot per frame, m."""
    from core.reference import lowest_geom_z

    data = mujoco.MjData(hum.model)
    feet = [hum.body_ids[k] for k, p in enumerate(hum.plan) if p.role == "foot"]
    geoms = np.flatnonzero(np.isin(hum.model.geom_bodyid, feet))
    out = []
    for q in ref.qpos:
        data.qpos[:] = q
        mujoco.mj_kinematics(hum.model, data)
        out.append(lowest_geom_z(hum.model, data, geoms))
    return np.array(out)


@pytest.mark.parametrize("amc,asf", [("05_06", "08"), ("02_01", "12")])
def test_the_standing_feet_are_on_the_floor(amc, asf):
    """Not only at frame 0: a walk's lowest foot is on the floor (within 2 cm) most of the
    time, and the ballet clip sinks into it less than when frame 0 set the floor alone."""
    clip = load(mocap(f"cmu/amc/{amc}.amc"), asf=mocap(f"cmu/asf/{asf}.asf"))
    hum = build(clip)
    ref = make_reference(clip, hum)
    low = _lowest_foot_heights(hum, ref)
    on_floor = np.mean(np.abs(low) < 0.02)
    if amc == "02_01":
        assert on_floor > 0.5
    else:  # measured: median -11 mm, 21 % of frames deeper than 2 cm (-68 mm median from frame
        # 0 alone; -27 mm and 53 % before its sole-up feet were rolled back: core.mocap.foot_roll)
        assert -0.02 < np.median(low) < 0.0 and np.mean(low < -0.02) < 0.3
    assert ref.lowest_root_z == pytest.approx(ref.qpos[:, 2].min())
    if amc == "05_06":
        assert ref.fps == 30 and ref.frames == 222  # 885 frames at 120 Hz -> every 4th
        assert ref.ee_pos.shape == (222, 5, 3) and sorted(ref.ee_names) == ["head", "lfoot", "lwrist", "rfoot", "rwrist"]
        assert ref.com.shape == (222, 3) and np.isfinite(ref.com).all()


def test_angles_never_jump_more_than_the_motion_itself():
    """No wrap or Euler-branch spikes: each joint's step is at most the file's own (unwrapped) step.

    The files do have real jumps (CMU 05_06 rfemur turns 64 degrees in 1/120 s at frame 165,
    cgspeed BVHs start with a T-pose frame); those stay, nothing is added on top.
    """
    for rel, asf in EXACT_CASES[:4]:
        clip = load(mocap(rel), asf=asf and mocap(asf))
        hum = build(clip, preset="full")
        ref = make_reference(clip, hum)
        sampled = clip.resample(ref.fps)
        for body, adr in zip(hum.plan, hum.hinge_qpos):
            if len(adr):
                ours = np.abs(np.diff(ref.qpos[:, adr], axis=0))
                theirs = np.abs(np.diff(sampled.motion.angles[:, clip.skeleton.dof_slices[body.joint]], axis=0))
                assert (ours.sum(axis=1) <= theirs.sum(axis=1) + 1e-6).all(), (rel, body.name)
        assert np.isfinite(ref.qvel).all()


def test_hinge_angles_recover_angles_across_gimbal_and_wraps():
    rng = np.random.default_rng(0)
    axes = np.array([[0, 0, 1.0], [0, 1.0, 0], [1.0, 0, 0]])  # ASF's z, y, x order (left-handed)
    t = np.linspace(0, 4 * np.pi, 400)
    truth = np.stack([1.2 * t, 1.4 * np.sin(t), -0.8 * t], axis=1) + rng.normal(0, 1e-3, (400, 3))
    rel = chain_matrix(axes, truth)
    got = hinge_angles(rel, axes)
    assert np.allclose(chain_matrix(axes, got), rel, atol=1e-9)
    assert np.abs(np.diff(got, axis=0)).max() < 0.2  # continuous through +-pi and beyond
    two = axes[:2]
    truth2 = np.stack([np.sin(t), 2.5 * np.cos(t)], axis=1)  # middle angle beyond pi/2
    got2 = hinge_angles(chain_matrix(two, truth2), two)
    assert np.allclose(chain_matrix(two, got2), chain_matrix(two, truth2), atol=1e-9)


def test_reference_saves_and_loads_without_pickle(tmp_path):
    clip = load(mocap("robust/bvh_python/test_freebvh.bvh"))
    ref = make_reference(clip, build(clip))
    ref.save(tmp_path / "ref.npz")
    back = Reference.load(tmp_path / "ref.npz")
    assert np.array_equal(back.qpos, ref.qpos) and back.body_names == ref.body_names


def test_the_generated_demo_clip_builds_and_replays_exactly(tmp_path):
    """`make demo` on a machine without ../shared uses a walk it writes itself."""
    from core.commands.demo import demo_clip

    path, _, _ = demo_clip(str(tmp_path), synthetic=True)
    clip = load(path)
    hum = build(clip)
    ref = make_reference(clip, hum)
    assert _replay_error(clip, hum, ref).max() < 1e-3
