"""A core Clip as a plain `.npz` file: what the Blender add-on writes for a training job.

    save_clip(clip, "motion.npz")
    clip = load_clip("motion.npz")          # also: core.mocap.load("motion.npz")

Only plain arrays (no pickles; loaded with allow_pickle=False). The skeleton is flattened:
per joint its name, parent, offset, translation flag, DoF count, limit flag and end-site
count; per DoF its axis, name and limits; the end sites concatenated in joint order. The
motion is the angles (F, ndof) and translations (F, J, 3) in core's units (metres,
radians, z up), so loading applies no conversion.
"""
import zipfile

import numpy as np

from ..errors import MocapFormatError
from .clip import Clip, Joint, Motion, Skeleton

FORMAT = "rfc-clip"
VERSION = 1
_REQUIRED = ("format", "version", "joint_names", "parents", "offsets", "has_translation", "dof_counts",
             "dof_axes", "dof_names", "has_limits", "limits", "end_site_counts", "end_sites", "angles",
             "translations", "fps")


def save_clip(clip, path):
    """Write `clip` to `path` (.npz, uncompressed) and return the path."""
    arrays = clip_arrays(clip)
    with open(path, "wb") as f:
        np.savez(f, **arrays)
    return path


def clip_arrays(clip):
    """{key: plain array} of `clip`, the content of a clip file (also stored inside other
    files, e.g. core.mocap.clipset, under a key prefix)."""
    joints = clip.skeleton.joints
    ndof = clip.skeleton.ndof
    limits = np.zeros((ndof, 2))
    for j, sl in zip(joints, clip.skeleton.dof_slices):
        if j.limits is not None and len(j.dof_names):
            limits[sl] = np.asarray(j.limits, float).reshape(-1, 2)
    ends = [np.asarray(e, float) for j in joints for e in j.end_sites]
    return dict(
        format=np.array(FORMAT), version=np.array(VERSION),
        joint_names=np.array([j.name for j in joints], dtype=str),
        parents=np.array([j.parent for j in joints], dtype=np.int64),
        offsets=np.array([np.asarray(j.offset, float) for j in joints]).reshape(-1, 3),
        has_translation=np.array([bool(j.has_translation) for j in joints]),
        dof_counts=np.array([len(j.dof_names) for j in joints], dtype=np.int64),
        dof_axes=np.concatenate([np.asarray(j.dof_axes, float).reshape(-1, 3) for j in joints]) if joints else np.zeros((0, 3)),
        dof_names=np.array([str(n) for j in joints for n in j.dof_names], dtype=str).reshape(-1),
        has_limits=np.array([j.limits is not None for j in joints]),
        limits=limits,
        end_site_counts=np.array([len(j.end_sites) for j in joints], dtype=np.int64),
        end_sites=np.array(ends).reshape(-1, 3),
        angles=np.asarray(clip.motion.angles, float),
        translations=np.asarray(clip.motion.translations, float),
        fps=np.array(float(clip.fps)),
        source=np.array(str(clip.source)), up_axis=np.array(str(clip.up_axis)), units=np.array(str(clip.units)),
        scale=np.array(float(clip.scale)),
    )


def load_clip(path):
    """Read a clip written by `save_clip`; raises MocapFormatError naming the file and the problem."""
    path = str(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as e:
        raise MocapFormatError(path, f"not a readable .npz clip ({e})") from None
    return clip_from_arrays(data, path)


def clip_from_arrays(data, path, what="clip file"):
    """The Clip of `clip_arrays` output `data` read from `path`; MocapFormatError naming
    the file and the problem when keys are missing or the arrays do not fit together."""
    missing = [k for k in _REQUIRED if k not in data]
    if missing:
        raise MocapFormatError(path, f"not an RFC {what}: missing {', '.join(missing)}")
    if str(data["format"]) != FORMAT or int(data["version"]) > VERSION:
        raise MocapFormatError(path, f"unsupported clip format {str(data['format'])!r} version {int(data['version'])}")
    try:
        return _clip_from_arrays(data, path)
    except (ValueError, IndexError, TypeError) as e:
        raise MocapFormatError(path, f"inconsistent clip arrays ({e})") from None


def _clip_from_arrays(d, path):
    names = [str(n) for n in d["joint_names"]]
    n = len(names)
    parents = d["parents"].astype(int)
    counts = d["dof_counts"].astype(int)
    ends = d["end_site_counts"].astype(int)
    ndof = int(counts.sum())
    checks = [
        (parents.shape == (n,) and d["offsets"].shape == (n, 3), "joint arrays differ in length"),
        (all(-1 <= p < i for i, p in enumerate(parents)), "every parent must come before its child"),
        (d["dof_axes"].shape == (ndof, 3) and len(d["dof_names"]) == ndof and d["limits"].shape == (ndof, 2),
         "DoF arrays do not match the DoF counts"),
        (d["end_sites"].shape == (int(ends.sum()), 3), "end sites do not match their counts"),
        (d["angles"].ndim == 2 and d["angles"].shape[1] == ndof, f"angles must be (frames, {ndof})"),
        (d["translations"].shape == (d["angles"].shape[0], n, 3), f"translations must be (frames, {n}, 3)"),
        (d["angles"].shape[0] >= 1, "no frames"),
        (np.isfinite(d["angles"]).all() and np.isfinite(d["translations"]).all(), "non-finite motion values"),
        (float(d["fps"]) > 0, "fps must be positive"),
    ]
    for ok, problem in checks:
        if not ok:
            raise MocapFormatError(path, problem)
    joints, a, e = [], 0, 0
    for i in range(n):
        k, m = counts[i], ends[i]
        joints.append(Joint(
            name=names[i], parent=int(parents[i]), offset=d["offsets"][i].astype(float),
            dof_axes=d["dof_axes"][a:a + k].astype(float), dof_names=tuple(str(s) for s in d["dof_names"][a:a + k]),
            limits=d["limits"][a:a + k].astype(float) if bool(d["has_limits"][i]) else None,
            end_sites=[d["end_sites"][e + q].astype(float) for q in range(m)],
            has_translation=bool(d["has_translation"][i])))
        a, e = a + k, e + m
    motion = Motion(angles=d["angles"].astype(float), translations=d["translations"].astype(float))
    get = lambda key, default: d[key].item() if key in d else default
    return Clip(Skeleton(joints), motion, float(d["fps"]), str(get("source", path)) or path,
                up_axis=str(get("up_axis", "z")), units=str(get("units", "m")), scale=float(get("scale", 1.0)))
