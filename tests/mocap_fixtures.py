"""Tiny valid mocap files as text, for tests that break them on purpose (no shared data needed)."""

TINY_BVH = """HIERARCHY
ROOT Hips
{
\tOFFSET 0.0 0.0 0.0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
\tJOINT Spine
\t{
\t\tOFFSET 0.0 10.0 0.0
\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\tJOINT Head
\t\t{
\t\t\tOFFSET 0.0 50.0 0.0
\t\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\t\tEnd Site
\t\t\t{
\t\t\t\tOFFSET 0.0 20.0 0.0
\t\t\t}
\t\t}
\t}
\tJOINT LeftUpLeg
\t{
\t\tOFFSET 10.0 -5.0 0.0
\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\tJOINT LeftLeg
\t\t{
\t\t\tOFFSET 0.0 -45.0 0.0
\t\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\t\tEnd Site
\t\t\t{
\t\t\t\tOFFSET 0.0 -45.0 0.0
\t\t\t}
\t\t}
\t}
}
MOTION
Frames: 3
Frame Time: 0.0333333
0.0 95.0 0.0 0.0 0.0 0.0 1.0 2.0 3.0 4.0 5.0 6.0 10.0 0.0 0.0 20.0 0.0 0.0
1.0 95.0 2.0 0.0 1.0 0.0 1.5 2.5 3.5 4.5 5.5 6.5 12.0 0.0 0.0 22.0 0.0 0.0
2.0 95.0 4.0 0.0 2.0 0.0 2.0 3.0 4.0 5.0 6.0 7.0 14.0 0.0 0.0 24.0 0.0 0.0
"""
"""Y up, cm, 5 joints, 18 channels, 3 frames; lines are 1-based as in an editor."""

TINY_ASF = """# tiny Acclaim skeleton
:version 1.10
:name tiny
:units
  mass 1.0
  length 0.45
  angle deg
:documentation
  a root, two legs of two bones, a spine and a head
:root
   order TX TY TZ RX RY RZ
   axis XYZ
   position 0 0 0
   orientation 0 0 0
:bonedata
  begin
     id 1
     name lfemur
     direction 0.34202 -0.939693 0
     length 7
     axis 0 0 20  XYZ
    dof rx ry rz
    limits (-160.0 20.0)
           (-70.0 70.0)
           (-60.0 70.0)
  end
  begin
     id 2
     name ltibia
     direction 0.34202 -0.939693 0
     length 7
     axis 0 0 20  XYZ
    dof rx
    limits (-10.0 170.0)
  end
  begin
     id 3
     name rfemur
     direction -0.34202 -0.939693 0
     length 7
     axis 0 0 -20  XYZ
    dof rx ry rz
    limits (-160.0 20.0)
           (-70.0 70.0)
           (-70.0 60.0)
  end
  begin
     id 4
     name rtibia
     direction -0.34202 -0.939693 0
     length 7
     axis 0 0 -20  XYZ
    dof rx
    limits (-10.0 170.0)
  end
  begin
     id 5
     name spine
     direction 0 1 0
     length 10
     axis 0 0 0  XYZ
    dof rx ry rz
  end
  begin
     id 6
     name head
     direction 0 1 0
     length 4
     axis 0 0 0  XYZ
  end
:hierarchy
  begin
    root lfemur rfemur spine
    lfemur ltibia
    rfemur rtibia
    spine head
  end
"""

TINY_BONES = {"root": 6, "lfemur": 3, "ltibia": 1, "rfemur": 3, "rtibia": 1, "spine": 3}


def tiny_amc(frames=3, header=True):
    """An AMC for TINY_ASF: `frames` frames of small, smooth values (degrees)."""
    lines = [":FULLY-SPECIFIED", ":DEGREES"] if header else []
    for f in range(1, frames + 1):
        lines.append(str(f))
        for bone, n in TINY_BONES.items():
            vals = [0.1 * f, 13.5, 0.2 * f, 1.0, 2.0 * f, 3.0] if bone == "root" else [f + k for k in range(n)]
            lines.append(bone + " " + " ".join(f"{v:g}" for v in vals))
    return "\n".join(lines) + "\n"


# ---- the shared files: which ASF an AMC plays on, and loading each once per test run ---------

AMC_SKELETON = {
    "backflip": "backflip.asf",
    "charleston1": "charleston.asf",
    "charleston2": "charleston.asf",
    "02_01": "12.asf",   # no 02.asf here; the source repo pairs it with 12 (same CMU bone set)
    "zeros": "08.asf",
}
"""AMC stem -> ASF under cmu/asf; the others use their subject's ASF if present, else 08
(the paper plays subjects 05, 88 and 90 on subject 08's skeleton)."""


def asf_for(amc_path):
    """The ASF (a Path) that an AMC of the shared data is loaded with."""
    from conftest import MOCAP

    stem = amc_path.stem
    own = MOCAP / "cmu" / "asf" / (stem.split("_")[0] + ".asf")
    return MOCAP / "cmu" / "asf" / AMC_SKELETON.get(stem, own.name if own.exists() else "08.asf")


_CACHE = {}


def load_shared(rel, asf=None):
    """core.mocap.load of a shared file (path under ../shared/mocap), cached for the session."""
    from conftest import mocap
    from core.mocap import load

    key = (rel, asf)
    if key not in _CACHE:
        path = mocap(rel)
        if asf is None and path.suffix == ".amc":
            asf_path = asf_for(path)
        else:
            asf_path = mocap(asf) if asf else None
        _CACHE[key] = load(path, asf=asf_path)
    return _CACHE[key]


def scaled_bvh(text, k):
    """BVH text with every OFFSET and every root position k times larger (rotations kept): the
    same motion, exported at another scale (a Mixamo file at twice the usual size)."""
    lines, out, in_motion, n_channels_root = text.splitlines(), [], False, None
    for line in lines:
        words = line.split()
        if words[:1] == ["OFFSET"]:
            line = line[: len(line) - len(line.lstrip())] + "OFFSET " + " ".join(f"{k * float(w):.6f}" for w in words[1:])
        elif words[:1] == ["CHANNELS"] and n_channels_root is None:
            n_channels_root = [w.endswith("position") for w in words[2:]]
        elif words[:1] == ["MOTION"]:
            in_motion = True
        elif in_motion and words and words[0][0] in "-0123456789." and not line.startswith("Frame"):
            vals = [float(w) for w in words]
            vals = [k * v if i < len(n_channels_root) and n_channels_root[i] else v for i, v in enumerate(vals)]
            line = " ".join(f"{v:.6f}" for v in vals)
        out.append(line)
    return "\n".join(out) + "\n"
