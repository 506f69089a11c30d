"""A small walking humanoid written as a BVH file, for the demo and tests when ../shared is absent.

The skeleton (Y up, centimetres, about 1.7 m tall) has hips, spine, neck, head, two arms of
three joints (upper arm, forearm, hand) and two legs of three joints plus toes. The motion is
a sinusoidal walk: legs and arms swing in opposition, knees bend in the swing phase, the
hips bob and travel forward (+Z) at `speed_m_s`, optionally turning at `turn_deg_s` (the yaw
is written wrapped to (-180, 180], as real files do).
"""
import numpy as np

# name, parent, offset (cm), channels: 'root' (6) or 'rot' (3)
_JOINTS = [
    ("Hips", None, (0.0, 0.0, 0.0), "root"),
    ("Spine", "Hips", (0.0, 12.0, 0.0), "rot"),
    ("Neck", "Spine", (0.0, 40.0, 0.0), "rot"),
    ("Head", "Neck", (0.0, 10.0, 0.0), "rot"),
    ("LeftArm", "Spine", (18.0, 36.0, 0.0), "rot"),
    ("LeftForeArm", "LeftArm", (0.0, -28.0, 0.0), "rot"),
    ("LeftHand", "LeftForeArm", (0.0, -25.0, 0.0), "rot"),
    ("RightArm", "Spine", (-18.0, 36.0, 0.0), "rot"),
    ("RightForeArm", "RightArm", (0.0, -28.0, 0.0), "rot"),
    ("RightHand", "RightForeArm", (0.0, -25.0, 0.0), "rot"),
    ("LeftUpLeg", "Hips", (9.0, -5.0, 0.0), "rot"),
    ("LeftLeg", "LeftUpLeg", (0.0, -43.0, 0.0), "rot"),
    ("LeftFoot", "LeftLeg", (0.0, -42.0, 0.0), "rot"),
    ("LeftToe", "LeftFoot", (0.0, -6.0, 12.0), "rot"),
    ("RightUpLeg", "Hips", (-9.0, -5.0, 0.0), "rot"),
    ("RightLeg", "RightUpLeg", (0.0, -43.0, 0.0), "rot"),
    ("RightFoot", "RightLeg", (0.0, -42.0, 0.0), "rot"),
    ("RightToe", "RightFoot", (0.0, -6.0, 12.0), "rot"),
]
_END_SITES = {"Head": (0.0, 20.0, 0.0), "LeftHand": (0.0, -18.0, 0.0), "RightHand": (0.0, -18.0, 0.0),
              "LeftToe": (0.0, 0.0, 6.0), "RightToe": (0.0, 0.0, 6.0)}
HIP_HEIGHT_CM = 96.0
"""Hip height that puts the feet (ankle 6 cm above the toe tips' level) on the floor."""
ROT = "Zrotation Xrotation Yrotation"
JOINT_NAMES = [j[0] for j in _JOINTS]


def _hierarchy():
    lines = ["HIERARCHY"]
    children = {name: [j for j in _JOINTS if j[1] == name] for name, *_ in _JOINTS}

    def block(joint, indent):
        name, parent, off, kind = joint
        pad = "\t" * indent
        lines.append(f"{pad}{'ROOT' if parent is None else 'JOINT'} {name}")
        lines.append(f"{pad}{{")
        lines.append(f"{pad}\tOFFSET {off[0]:.4f} {off[1]:.4f} {off[2]:.4f}")
        chans = f"6 Xposition Yposition Zposition {ROT}" if kind == "root" else f"3 {ROT}"
        lines.append(f"{pad}\tCHANNELS {chans}")
        for child in children[name]:
            block(child, indent + 1)
        if name in _END_SITES:
            e = _END_SITES[name]
            lines.extend([f"{pad}\tEnd Site", f"{pad}\t{{", f"{pad}\t\tOFFSET {e[0]:.4f} {e[1]:.4f} {e[2]:.4f}", f"{pad}\t}}"])
        lines.append(f"{pad}}}")

    block(_JOINTS[0], 0)
    return lines


def walk_motion(frames, fps, speed_m_s=1.2, turn_deg_s=0.0, step_hz=0.9):
    """(frames, channels) values in file order: cm for positions, degrees for rotations."""
    t = np.arange(frames) / fps
    phase = 2 * np.pi * step_hz * t
    rot = {name: np.zeros((frames, 3)) for name in JOINT_NAMES}  # (Z, X, Y) degrees per joint
    swing = 25.0 * np.sin(phase)
    rot["LeftUpLeg"][:, 1] = -swing
    rot["RightUpLeg"][:, 1] = swing
    rot["LeftLeg"][:, 1] = 30.0 * np.clip(np.sin(phase + 1.2), 0, None)
    rot["RightLeg"][:, 1] = 30.0 * np.clip(np.sin(phase + 1.2 + np.pi), 0, None)
    rot["LeftArm"][:, 1] = 0.8 * swing
    rot["RightArm"][:, 1] = -0.8 * swing
    rot["LeftArm"][:, 0] = 8.0
    rot["RightArm"][:, 0] = -8.0
    rot["LeftForeArm"][:, 1] = -15.0
    rot["RightForeArm"][:, 1] = -15.0
    rot["Spine"][:, 2] = 4.0 * np.sin(phase)
    yaw = turn_deg_s * t
    rot["Hips"][:, 2] = (yaw + 180.0) % 360.0 - 180.0  # wrapped, as files write angles
    # Travel along the heading: forward is +Z at yaw 0, yaw turns about +Y.
    step = speed_m_s * 100.0 / fps
    heading = np.deg2rad(yaw)
    x = np.concatenate([[0.0], np.cumsum(step * np.sin(heading[:-1]))])
    z = np.concatenate([[0.0], np.cumsum(step * np.cos(heading[:-1]))])
    y = HIP_HEIGHT_CM - 2.0 + 2.0 * np.cos(2 * phase)
    cols = [x, y, z]
    for name in JOINT_NAMES:
        cols += [rot[name][:, 0], rot[name][:, 1], rot[name][:, 2]]
    return np.stack(cols, axis=1)


def walk_bvh_text(frames=90, fps=30.0, **motion):
    """The whole BVH file as a string; `motion` goes to walk_motion."""
    data = walk_motion(frames, fps, **motion)
    lines = _hierarchy() + ["MOTION", f"Frames: {frames}", f"Frame Time: {1.0 / fps:.7f}"]
    lines += [" ".join(f"{v:.4f}" for v in row) for row in data]
    return "\n".join(lines) + "\n"


def write_walk_bvh(path, frames=90, fps=30.0, **motion):
    """Write the synthetic walk to `path` (a .bvh) and return the path."""
    with open(path, "w") as f:
        f.write(walk_bvh_text(frames, fps, **motion))
    return path
