"""Left-right mirror images of pose features (core.kinematic.mirror, DataConfig.mirror)."""
import mujoco
import numpy as np
import pytest

from conftest import ROOT, mocap
from core.kinematic.dataset import Windows, load_clips
from core.kinematic.mirror import Mirror, MirrorError, counterpart
from core.kinematic.poses import PoseLayout, features, root_start, to_qpos
from core.mocap.synthetic import walk_bvh_text
from core.synthesis.gait import clip_run, gait_figures

FPS = 30.0


def synthetic_data(tmp_path, text=None, name="walk.bvh", **motion):
    path = tmp_path / name
    path.write_text(text or walk_bvh_text(frames=120, fps=FPS, **motion))
    return load_clips([str(path)], fps=FPS)


def body_positions(humanoid, qpos):
    """(F, bodies, 3) world positions of every body but the world, by kinematics."""
    model, data = humanoid.model, mujoco.MjData(humanoid.model)
    out = []
    for q in qpos:
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        out.append(data.xpos[1:].copy())
    return np.array(out)


def mirrored_qpos(mirror, qpos):
    """A clip's mirror image as qpos (F - 1, nq) of its frames after the first, integrated from
    the first frame's root (the start to_qpos needs)."""
    return to_qpos(mirror(features(qpos, FPS))[1:], FPS, *root_start(qpos[0]))


def reflected_about_start(mirror, qpos, positions):
    """positions (F, bodies, 3) of a clip reflected through the vertical plane of its first
    frame's root along its heading (the mirror's heading frame placed at that root)."""
    xy, heading = root_start(qpos[0])
    c, s = np.cos(heading), np.sin(heading)
    turn = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    world = turn @ mirror.heading_mirror @ turn.T
    origin = np.array([xy[0], xy[1], 0.0])
    return (positions - origin) @ world.T + origin


def test_sides_pair_by_name_in_the_usual_naming_schemes():
    names = ["lfemur", "rfemur", "lowerback", "LeftFoot", "RightFoot", "Foot_L", "Foot_R", "hand.l", "hand.r", "lFoot",
             "rFoot", "Spine"]
    assert counterpart("lfemur", names) == ("rfemur", True)
    assert counterpart("rfemur", names) == ("lfemur", False)
    assert counterpart("lowerback", names) == ("lowerback", False)  # 'rowerback' is no body: the middle
    assert counterpart("LeftFoot", names) == ("RightFoot", True)
    assert counterpart("Foot_R", names) == ("Foot_L", False)
    assert counterpart("hand.l", names) == ("hand.r", True)
    assert counterpart("lFoot", names) == ("rFoot", True)
    assert counterpart("Spine", names) == ("Spine", False)


def test_the_mirror_puts_every_body_where_its_other_side_s_reflection_was(tmp_path):
    data = synthetic_data(tmp_path, turn_deg_s=15.0)
    hum, q = data.humanoid, data.qpos[0]
    mirror = Mirror.of(hum, data.feats)
    f = features(q, FPS)
    np.testing.assert_allclose(mirror(mirror(f)), f, atol=1e-12)  # an involution
    np.testing.assert_allclose(mirror.body_mirror, np.diag([-1.0, 1.0, 1.0]), atol=1e-9)  # the skeleton's side axis is x

    names = [hum.model.body(i).name for i in range(1, hum.model.nbody)]
    swap = [names.index(counterpart(n, names)[0]) for n in names]
    assert sorted(swap) == list(range(len(names))) and swap != list(range(len(names)))
    original = body_positions(hum, q)
    image = body_positions(hum, mirrored_qpos(mirror, q))
    # the synthetic skeleton is exactly symmetric: each body lands on its counterpart's reflection
    np.testing.assert_allclose(image, reflected_about_start(mirror, q, original[1:, swap]), atol=1e-6)

    plain, mirrored = gait_figures(clip_run(hum, q[1:], FPS)), gait_figures(clip_run(hum, mirrored_qpos(mirror, q), FPS))
    assert plain["net_turn_rad_s"] > 0.2 and mirrored["net_turn_rad_s"] == pytest.approx(-plain["net_turn_rad_s"], abs=1e-6)
    assert mirrored["speed_m_s"] == pytest.approx(plain["speed_m_s"], rel=1e-6)
    assert mirrored["stance_left_pct"] == pytest.approx(plain["stance_right_pct"], abs=1.0)
    assert mirrored["stance_right_pct"] == pytest.approx(plain["stance_left_pct"], abs=1.0)


@pytest.mark.parametrize("clip", ["cmu_locomotion/35_02.bvh", "cmu/amc/05_06.amc"])
def test_real_takes_mirror_onto_their_other_side(clip):
    """A CMU BVH take and an ASF/AMC one (lfemur / rfemur): the mirror image walks as fast and
    turns the other way, its bodies (their joints) within the skeleton's own asymmetry of the
    reflection of their counterparts. (Its stance per foot is not the other foot's: each
    foot's box is built from that foot's flat frame, and on 35_02 the two boxes' lowest
    points differ by 9 mm in the same pose.)"""
    data = load_clips([str(mocap(clip))], asf=str(mocap("cmu/asf/08.asf")) if clip.endswith(".amc") else None, fps=FPS)
    hum, q = data.humanoid, data.qpos[0]
    mirror = Mirror.of(hum, data.feats)
    names = [hum.model.body(i).name for i in range(1, hum.model.nbody)]
    swap = [names.index(counterpart(n, names)[0]) for n in names]
    image = body_positions(hum, mirrored_qpos(mirror, q))
    off = np.linalg.norm(image - reflected_about_start(mirror, q, body_positions(hum, q)[1:, swap]), axis=-1)
    assert np.median(off) < 0.02 and off.max() < 0.1
    plain, mirrored = gait_figures(clip_run(hum, q[1:], FPS)), gait_figures(clip_run(hum, mirrored_qpos(mirror, q), FPS))
    assert mirrored["speed_m_s"] == pytest.approx(plain["speed_m_s"], rel=0.01)
    assert mirrored["net_turn_rad_s"] == pytest.approx(-plain["net_turn_rad_s"], abs=0.02)


def test_a_skeleton_without_sides_or_symmetry_cannot_be_mirrored(tmp_path):
    bandai = load_clips([str(mocap("bandai/dataset-2_normal/dataset-2_walk_normal_001.bvh"))], fps=FPS)
    with pytest.raises(MirrorError, match="rest pose is not a mirror image of itself"):  # its limbs rest along +-x
        Mirror.of(bandai.humanoid, bandai.feats)
    text = walk_bvh_text(frames=60, fps=FPS)
    nameless = text.replace("Left", "Port").replace("Right", "Starboard")
    data = synthetic_data(tmp_path, nameless, "nameless.bvh")
    with pytest.raises(MirrorError, match="names a side"):
        Mirror.of(data.humanoid, data.feats)
    lopsided = text.replace("OFFSET 9.0000 -5.0000 0.0000", "OFFSET 15.0000 -5.0000 0.0000")  # the left hip only
    assert lopsided != text
    data = synthetic_data(tmp_path, lopsided, "lopsided.bvh")
    with pytest.raises(MirrorError, match=r"not a mirror image of itself: .*Left.*mm from .*Right"):
        Mirror.of(data.humanoid, data.feats)


def test_mirrored_windows_are_the_mirror_images_of_the_clip_s_windows(tmp_path):
    data = synthetic_data(tmp_path)
    mirror = Mirror.of(data.humanoid, data.feats)
    plain = Windows.from_clips(data, [0], 30, 60, stride=2)
    both = Windows.from_clips(data, [0], 30, 60, stride=2, mirror=mirror)
    assert plain.mirrored is None and len(both) == 2 * len(plain) and both.mirrored.sum() == len(plain)
    np.testing.assert_array_equal(both.offset[both.mirrored], plain.offset)
    np.testing.assert_array_equal(both.gather(np.flatnonzero(~both.mirrored)), plain.gather(np.arange(len(plain))))
    images = both.gather(np.flatnonzero(both.mirrored))
    np.testing.assert_allclose(images, mirror(plain.gather(np.arange(len(plain)))), atol=1e-5)
    assert PoseLayout.for_nq(data.qpos[0].shape[1]).dim == images.shape[-1]


def test_a_mirrored_hinge_stays_on_one_turn_through_the_clip():
    """The bundled set's knees (its runs, 38_03) swing their Euler angles through up to a turn
    about the middle of all clips' data: put on a turn frame by frame, their mirror images
    jumped 2 pi from one frame to the next (the same pose, but a PD target a turn away), and
    a CVAE trained on them forecast the jumps. One turn per clip keeps each as smooth as its
    original."""
    from core.kinematic.dataset import clipset_data
    from core.mocap.clipset import load_clipset

    path = ROOT / "models" / "cmu_locomotion" / "clips.npz"
    data = clipset_data(load_clipset(path), path)
    mirror = Mirror.of(data.humanoid, data.feats)
    for name, f in zip(data.names, data.feats):
        hinges = mirror.layout.hinges
        assert np.abs(np.diff(mirror(f)[:, hinges], axis=0)).max() == pytest.approx(
            np.abs(np.diff(f[:, hinges], axis=0)).max(), abs=1e-6), name
