"""`python -m core inspect FILE [--asf ASF] [--up auto|y|z] [--units U] [--fps F] [--json]`."""
import json

from ..cli import CommandError
from ..mocap import UNITS_M, load


def add_parser(subparsers):
    p = subparsers.add_parser("inspect", help="print a BVH or ASF/AMC clip's skeleton and motion summary",
                              description="Print the skeleton (joints, channels) and the motion summary "
                                          "(frames, fps, duration, height, up axis, units) of a clip.")
    p.add_argument("file", help=".bvh, or .amc (with --asf, or its subject's .asf found beside it or in ../asf)")
    p.add_argument("--asf", help="skeleton of an .amc (any CMU subject's ASF fits any CMU AMC)")
    p.add_argument("--up", default="auto", choices=("auto", "y", "z"), help="up axis of the file (default: detect)")
    p.add_argument("--units", default="auto", metavar="UNIT",
                   help=f"length unit of the file: auto, {', '.join(UNITS_M)}, or metres per unit (default: auto)")
    p.add_argument("--fps", type=float, help="frame rate of an .amc (default 120, CMU's); ignored for .bvh")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")


def parse_units(text):
    """'auto', a UNITS_M name, or a positive number of metres per unit."""
    if text == "auto" or text in UNITS_M:
        return text
    try:
        value = float(text)
    except ValueError:
        value = 0.0
    if not value > 0:
        raise CommandError(f"--units {text!r}: use auto, {', '.join(UNITS_M)} or a positive number of metres per unit")
    return value


def describe(clip):
    """summary() plus the joints with their parents and channels (JSON-ready)."""
    out = clip.summary()
    skel = clip.skeleton
    out["skeleton"] = [{
        "name": j.name,
        "parent": skel.joints[j.parent].name if j.parent >= 0 else None,
        "channels": (["position"] if j.has_translation else []) + list(j.dof_names),
        "end_sites": len(j.end_sites),
    } for j in skel.joints]
    return out


def format_text(info):
    """The human-readable report."""
    lines = [
        f"file       {info['source']}",
        f"frames     {info['frames']} at {info['fps']:g} fps ({info['duration_s']:.3f} s)",
        f"height     {info['height_m']:.3f} m (first frame)",
        f"up axis    {info['up_axis']} (converted to z up)",
        f"units      {info['units']} ({info['metres_per_unit']:g} m per unit)",
        f"joints     {info['joints']} with {info['dofs']} rotation DoFs, {info['channels']} channels, "
        f"{info['end_sites']} end sites",
        "",
        f"  {'#':>3}  {'joint':<24} {'parent':<24} channels (rotations in the order they apply)",
    ]
    for k, j in enumerate(info["skeleton"]):
        chans = " ".join(j["channels"]) or "-"
        lines.append(f"  {k:>3}  {j['name']:<24} {j['parent'] or '-':<24} {chans}")
    return "\n".join(lines)


def run(args):
    if args.fps is not None and not args.fps > 0:
        raise CommandError(f"--fps {args.fps:g}: a frame rate must be positive")
    clip = load(args.file, asf=args.asf, up_axis=args.up, units=parse_units(args.units), fps=args.fps)
    info = describe(clip)
    print(json.dumps(info) if args.json else format_text(info))
    return 0
