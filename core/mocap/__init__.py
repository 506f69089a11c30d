"""Motion capture in: BVH and ASF/AMC files -> `Clip` (metres, radians, z up).

    clip = load("05_06.amc", asf="08.asf")
    clip.joint_positions()        # (frames, joints, 3) metres, z up
    clip.resample(30)             # the policy runs at 30 Hz
"""
import os

from ..errors import MocapFormatError
from .amc import CMU_FPS, parse_amc
from .asf import parse_asf
from .bvh import parse_bvh
from .clip import Clip, Joint, Motion, Skeleton
from .clipfile import load_clip, save_clip
from .clipset import ClipSet, load_clipset, save_clipset
from .convert import UNITS_M, figure_height_m, rescaled, scale_note, to_metres_z_up

__all__ = ["load", "save_clip", "load_clip", "ClipSet", "load_clipset", "save_clipset", "Clip", "Joint", "Motion", "Skeleton", "MocapFormatError", "UNITS_M", "find_asf",
           "figure_height_m", "scale_note"]


def find_asf(amc_path):
    """The ASF of a CMU-named AMC ('05_06.amc' -> '05.asf') beside it or in ../asf, or None."""
    folder, name = os.path.split(os.path.abspath(amc_path))
    subject = name.split("_")[0].split(".")[0]
    for cand in (os.path.join(folder, subject + ".asf"), os.path.join(folder, "..", "asf", subject + ".asf")):
        if os.path.isfile(cand):
            return os.path.normpath(cand)
    return None


def load(path, asf=None, up_axis="auto", units="auto", fps=None, scale=1.0, target_height=None):
    """Read a clip from a .bvh, an .amc with its .asf skeleton, or an .npz written by save_clip.

    up_axis: 'auto' (detected from the posed skeleton), 'y' or 'z'.
    units: 'auto' (BVH: detected from the skeleton's height; ASF: its declared :units),
        one of UNITS_M ('m', 'dm', 'cm', 'mm', 'inch', 'cmu') or metres per file unit.
    fps: frame rate of an AMC (they do not store it; CMU's are 120 Hz). Ignored for BVH.
    scale: the figure this many times larger than its units make it (BVH, AMC);
    target_height: or scaled to this height in metres (wins over scale). See
        convert.scale_note for a figure whose height is not a person's.
    An AMC can be played on the skeleton of another subject with the same bone set.
    Raises MocapFormatError (file, line, problem) for anything it cannot read.
    """
    path = os.fspath(path)
    if fps is not None and not fps > 0:
        raise ValueError(f"fps must be positive, got {fps}")
    if not os.path.exists(path):
        raise MocapFormatError(path, "no such file")
    ext = os.path.splitext(path)[1].lower()
    if ext == ".bvh":
        skeleton, motion, file_fps = parse_bvh(path)
        raw = Clip(skeleton, motion, file_fps, path)
        return rescaled(raw, to_metres_z_up(raw, up_axis, units), scale, target_height)
    if ext == ".amc":
        asf = asf or find_asf(path)
        if asf is None:
            raise MocapFormatError(path, "an AMC needs its skeleton: give the .asf file (asf=... or --asf)")
        if not os.path.exists(asf):
            raise MocapFormatError(asf, "no such file")
        skel = parse_asf(asf)
        motion, amc_fps = parse_amc(path, skel, fps or CMU_FPS)
        raw = Clip(skel.skeleton, motion, amc_fps, path)
        clip = to_metres_z_up(raw, "y" if up_axis == "auto" else up_axis, skel.metres_per_unit if units == "auto" else units)
        return rescaled(raw, clip, scale, target_height)
    if ext == ".npz":  # a clip exported by the Blender add-on (core.mocap.clipfile); already metres, z up
        return load_clip(path)
    if ext == ".asf":
        raise MocapFormatError(path, "an .asf is a skeleton without motion: load the .amc with asf=this file")
    raise MocapFormatError(path, f"unknown file type {ext or '(none)'!r}: expected .bvh, .amc or .npz")
