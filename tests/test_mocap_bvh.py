"""What the BVH parser makes of channels: Euler orders, root channel order, position channels."""
import itertools

import numpy as np
import pytest

from core.mocap import load
from core.rotations import euler_matrix


def _bvh(tmp_path, joints, rows, name="t.bvh", frame_time="0.0333333", end_site=(0, 10, 0)):
    """joints: [(name, parent index, offset, channels list)]; rows: lists of values; leaves get end_site."""
    out, children = ["HIERARCHY"], {i: [k for k, j in enumerate(joints) if j[1] == i] for i in range(len(joints))}

    def block(i, pad):
        name, parent, off, chans = joints[i]
        out.append(f"{pad}{'ROOT' if parent < 0 else 'JOINT'} {name}")
        out.append(pad + "{")
        out.append(f"{pad} OFFSET {off[0]} {off[1]} {off[2]}")
        if chans:
            out.append(f"{pad} CHANNELS {len(chans)} {' '.join(chans)}")
        for k in children[i]:
            block(k, pad + "  ")
        if not children[i]:
            e = end_site
            out.append(f"{pad} End Site\n{pad} {{\n{pad}  OFFSET {e[0]} {e[1]} {e[2]}\n{pad} }}")
        out.append(pad + "}")

    block(0, "")
    out += ["MOTION", f"Frames: {len(rows)}", f"Frame Time: {frame_time}"] + [" ".join(map(str, r)) for r in rows]
    path = tmp_path / name
    path.write_text("\n".join(out) + "\n")
    return path


ROOT6 = ["Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation"]


@pytest.mark.parametrize("order", ["".join(p) for p in itertools.permutations("XYZ")])
def test_every_euler_order_composes_as_listed(tmp_path, order):
    chans = [f"{c}rotation" for c in order]
    angles = [30.0, -50.0, 70.0]
    path = _bvh(tmp_path, [("Hips", -1, (0, 0, 0), ROOT6), ("Spine", 0, (0, 0, 50), chans)],
                [[0, 0, 90, 0, 0, 0] + angles])
    clip = load(path, up_axis="z", units="cm")  # no axis change: local rotations are the file's
    local = clip.local_rotations()[0, 1]
    np.testing.assert_allclose(local, euler_matrix(order, np.deg2rad(angles)), atol=1e-12)


def test_root_channels_in_any_order(tmp_path):
    chans = ["Yrotation", "Zposition", "Xrotation", "Xposition", "Zrotation", "Yposition"]
    path = _bvh(tmp_path, [("Hips", -1, (5, 5, 5), chans), ("Spine", 0, (0, 0, 50), ["Zrotation"])],
                [[10, 3, 20, 1, 30, 2, 0]])
    clip = load(path, up_axis="z", units="m")
    np.testing.assert_allclose(clip.joint_positions()[0, 0], [1, 2, 3])  # the channels replace the root OFFSET
    np.testing.assert_allclose(clip.local_rotations()[0, 0], euler_matrix("yxz", np.deg2rad([10, 20, 30])), atol=1e-12)


def test_joint_without_channels_and_names_with_colons(tmp_path):
    path = _bvh(tmp_path, [("mixamorig:Hips", -1, (0, 0, 0), ROOT6), ("mixamorig:Spine", 0, (0, 0, 50), []),
                           ("mixamorig:Head", 1, (0, 0, 30), ["Zrotation", "Xrotation", "Yrotation"])],
                [[0, 0, 100, 0, 0, 0, 0, 0, 0]])
    clip = load(path, up_axis="z", units="cm")
    assert clip.skeleton.names == ["mixamorig:Hips", "mixamorig:Spine", "mixamorig:Head"]
    assert clip.skeleton.joints[1].dof_names == ()
    np.testing.assert_allclose(clip.joint_positions()[0, 2], [0, 0, 1.8], atol=1e-12)


def _stretch_case(tmp_path, spine_values):
    chans = ROOT6 + []
    joints = [("Hips", -1, (0, 0, 0), chans), ("Spine", 0, (0, 0, 50), ["Xposition", "Yposition", "Zposition",
                                                                        "Zrotation", "Xrotation", "Yrotation"]),
              ("Head", 1, (0, 0, 30), ["Zrotation"])]
    rows = [[0, 0, 100, 0, 0, 0] + list(v) + [0, 0, 0, 0] for v in spine_values]
    return load(_bvh(tmp_path, joints, rows), up_axis="z", units="cm")


def test_position_channels_as_the_position(tmp_path):
    """Values near OFFSET (Bandai, MotionBuilder): the joint's local position, as in Blender."""
    clip = _stretch_case(tmp_path, [(0, 0, 50), (0, 0, 52), (0, 1, 49)])
    np.testing.assert_allclose(clip.joint_positions()[:, 1], [[0, 0, 1.5], [0, 0, 1.52], [0, 0.01, 1.49]], atol=1e-12)


def test_position_channels_as_displacements(tmp_path):
    """Values near zero with a non-zero OFFSET (MakeHuman): added to OFFSET, bones keep their length."""
    clip = _stretch_case(tmp_path, [(0, 0, 0), (0, 0, 2), (0, 1, -1)])
    np.testing.assert_allclose(clip.joint_positions()[:, 1], [[0, 0, 1.5], [0, 0, 1.52], [0, 0.01, 1.49]], atol=1e-12)


def test_frame_rates_from_frame_time(tmp_path):
    joints = [("Hips", -1, (0, 0, 0), ROOT6), ("Spine", 0, (0, 50, 0), [])]
    for ft, fps in [("0.0083333", 120.0), ("0.008333", 120.0), ("0.0417083750417", 23.976), ("0.027", 37.037),
                    ("0.04", 25.0), ("0.01", 100.0)]:
        clip = load(_bvh(tmp_path, joints, [[0] * 6] * 3, frame_time=ft))
        assert clip.fps == pytest.approx(fps, rel=1e-5), ft


@pytest.mark.parametrize("units,scale", [("cm", 0.01), ("m", 1.0), ("mm", 0.001), ("inch", 0.0254), (0.5, 0.5)])
def test_units_option(tmp_path, units, scale):
    joints = [("Hips", -1, (0, 0, 0), ROOT6), ("Spine", 0, (0, 50, 0), [])]
    clip = load(_bvh(tmp_path, joints, [[0, 10, 0, 0, 0, 0]]), units=units)
    assert clip.scale == scale
    np.testing.assert_allclose(clip.joint_positions()[0, 1], [0, 0, 60 * scale], atol=1e-12)  # y up -> z up


@pytest.mark.parametrize("height_units,unit", [(1.7, "m"), (17, "dm"), (170, "cm"), (1700, "mm"), (67, "inch"),
                                               (30, "cmu")])
def test_units_detected_from_height(tmp_path, height_units, unit):
    h = height_units
    joints = [("Hips", -1, (0, 0, 0), ROOT6), ("Head", 0, (0, 0.5 * h, 0), []), ("Leg", 0, (0.1 * h, -0.05 * h, 0), []),
              ("Foot", 2, (0, -0.45 * h, 0), [])]
    clip = load(_bvh(tmp_path, joints, [[0, 0.5 * h, 0, 0, 0, 0]] * 2, end_site=(0, 0, 0)))
    assert clip.height_m() == pytest.approx(h * clip.scale)
    assert clip.units == unit and clip.up_axis == "y"


def test_up_axis_detected_from_the_posed_figure(tmp_path):
    """A Y-up skeleton whose root rotation lays it along Z is Z up (what matters is the motion)."""
    joints = [("Hips", -1, (0, 0, 0), ROOT6), ("Head", 0, (0, 80, 0), []), ("Leg", 0, (10, -5, 0), []),
              ("Foot", 2, (0, -85, 0), [])]
    standing_in_z = load(_bvh(tmp_path, joints, [[0, 0, 90, 0, 90, 0]] * 2, name="z.bvh"))
    standing_in_y = load(_bvh(tmp_path, joints, [[0, 90, 0, 0, 0, 0]] * 2, name="y.bvh"))
    assert standing_in_z.up_axis == "z" and standing_in_y.up_axis == "y"
    for clip in (standing_in_z, standing_in_y):
        pos = clip.joint_positions()[0]
        assert pos[1, 2] > pos[0, 2] > pos[3, 2]  # head above hips above foot, z up after loading
