"""The clips a trained forecaster learned from, prepared as it saw them (ClipData).

    data = model_clips(fc)                  # all its clips: synthesis, gait --model
    held = model_clips(fc, held_out=True)   # those its split kept out of training: Table 1

A shipped model (models/<name>/) carries no mocap files: its clips are packed in
`clips.npz` (core.mocap.clipset, written by `python -m core pack-clips`) in the folder above
its kinematic job, and that file takes precedence when present. Otherwise the clips are read
from the files its job's `data.clips` names, as before (user-trained synthesizers, the live
training folders). Both give the same ClipData (names, qpos, humanoid), so a model plays the
same wherever its clips come from.
"""
import os
import pathlib

from ..mocap.clipset import FILE_NAME as CLIPSET_FILE
from .dataset import DatasetError, check_signature, clipset_data, dataset_humanoid, job_relative, load_clips


def clipset_path(forecaster):
    """<the kinematic job's parent folder>/clips.npz when it exists, else None."""
    path = pathlib.Path(forecaster.job_dir).parent / CLIPSET_FILE
    return path if path.exists() else None


def model_clips(forecaster, held_out=False):
    """ClipData of `forecaster`'s clips (held_out: only those its clip-disjoint split kept
    out of training), with the repair and hinge alignment of its job (older models:
    unrepaired, unaligned). DatasetError / MocapFormatError naming the file on bad data."""
    if held_out and not set(forecaster.meta.get("test_clips") or ()):
        raise DatasetError(f"{forecaster.job_dir}: the model holds no clip out of training (no held-out clip to evaluate on)")
    packed = clipset_path(forecaster)
    if packed is not None:
        return _packed_clips(forecaster, packed, held_out)
    from .models import clip_paths

    d = forecaster.meta["job"]["data"]
    asf = job_relative([d["asf"]], forecaster.job_dir)[0] if d.get("asf") else None
    repair, align, sig = d.get("repair", False), d.get("align_hinges", False), forecaster.meta.get("signature")
    if not held_out:
        return load_clips(clip_paths(forecaster), asf, d.get("fps", 30.0), signature=sig, repair=repair, align=align)
    # held-out clips aligned to the humanoid of the whole dataset (its first clip), not of their own first
    humanoid = model_humanoid(forecaster) if align else None
    return load_clips(clip_paths(forecaster, held_out=True), asf, d.get("fps", 30.0), signature=sig,
                      repair=repair, align=align, humanoid=humanoid)


def model_humanoid(forecaster):
    """The humanoid `forecaster`'s clips were converted to, before its ranges widened to hold
    them (built from its first clip: the packed set's source clip, or its first clip file)."""
    packed = clipset_path(forecaster)
    if packed is None:
        return dataset_humanoid(forecaster.meta["job"]["data"], forecaster.meta.get("signature"), forecaster.job_dir)
    from ..humanoid import build
    from ..mocap.clipset import load_clipset

    return build(load_clipset(packed).clip)


def _packed_clips(forecaster, path, held_out):
    from ..mocap.clipset import load_clipset
    from .dataset import skeleton_signature

    cs = load_clipset(path)
    d, meta = forecaster.meta["job"]["data"], forecaster.meta
    wanted = dict(fps=float(d.get("fps", 30.0)), repair=bool(d.get("repair", False)),
                  align=bool(d.get("align_hinges", False)))
    have = dict(fps=cs.fps, repair=cs.repair, align=cs.align)
    if have != wanted:
        raise DatasetError(f"{path}: its clips were packed with {have}, the model at {forecaster.job_dir} "
                           f"was trained with {wanted}; pack them again with `python -m core pack-clips`")
    trained = set(meta.get("train_clips") or ()) | set(meta.get("test_clips") or ())
    if trained and trained != set(cs.names):
        diff = sorted(trained ^ set(cs.names))
        raise DatasetError(f"{path}: its clips are not the model's ({len(cs.names)} packed, {len(trained)} in "
                           f"the model; differ in {', '.join(diff[:5])}{' ...' if len(diff) > 5 else ''})")
    if meta.get("signature"):
        check_signature(skeleton_signature(cs.clip.skeleton), meta["signature"], str(path))
    names = None
    if held_out:
        train = set(meta.get("train_clips") or ())
        names = [n for n in cs.names if n not in train]
    return clipset_data(cs, path, names)


def source_paths(forecaster, source_dir=None):
    """The paths of `forecaster`'s clip files: its job's (the relative ones from its folder),
    or with `source_dir` the files of the same names in that folder (a shipped model's
    config names clips it does not carry)."""
    from .models import clip_paths

    if source_dir is None:
        return clip_paths(forecaster)
    names = [os.path.basename(p) for p in job_relative(forecaster.meta["job"]["data"]["clips"], forecaster.job_dir)]
    paths = [os.path.join(source_dir, n) for n in names]
    missing = [p for p in paths if not os.path.isfile(p)]
    if missing:
        raise DatasetError(f"{source_dir}: lacks {len(missing)} of the model's {len(paths)} clips "
                           f"({', '.join(os.path.basename(p) for p in missing[:5])})")
    return sorted(paths)
