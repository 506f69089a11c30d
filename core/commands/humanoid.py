"""`python -m core humanoid (FILE | --asf ASF) [--preset P] [--mass KG] [--out model.xml] [--json]`."""
import json
import os

from ..cli import CommandError
from .inspect import parse_units


def add_parser(subparsers):
    p = subparsers.add_parser("humanoid", help="build the MuJoCo humanoid of a clip or an ASF skeleton",
                              description="Build the simulated humanoid (MjSpec) and print its figures; "
                                          "--out writes MJCF XML that loads in plain MuJoCo.")
    p.add_argument("file", nargs="?", help=".bvh or .amc clip (omit to build from --asf alone, in its rest pose)")
    p.add_argument("--asf", help="ASF skeleton (of the .amc, or on its own)")
    p.add_argument("--preset", default="auto", choices=("auto", "cmu", "full"),
                   help="auto: the paper's 38-DoF humanoid for CMU skeletons, else full (default)")
    p.add_argument("--mass", type=float, default=None, help="total body mass in kg (default 65)")
    p.add_argument("--up", default="auto", choices=("auto", "y", "z"))
    p.add_argument("--units", default="auto", metavar="UNIT")
    p.add_argument("--out", help="write the model as MJCF XML here")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def load_skeleton_clip(path, asf):
    """A clip from FILE, or a one-frame rest-pose clip of an ASF skeleton alone."""
    from ..mocap import Clip, Motion, load, parse_asf
    from ..mocap.convert import to_metres_z_up
    import numpy as np

    if path:
        return load(path, asf=asf)
    if not asf:
        raise CommandError("give a clip FILE or --asf ASF")
    if not os.path.exists(asf):
        raise CommandError(f"{asf}: no such file")
    parsed = parse_asf(asf)
    skel = parsed.skeleton
    motion = Motion(angles=np.zeros((1, skel.ndof)), translations=np.array([[j.offset for j in skel.joints]]))
    return to_metres_z_up(Clip(skel, motion, 120.0, asf), "y", parsed.metres_per_unit)


def run(args):
    from ..humanoid import HumanoidConfig, build

    parse_units(args.units)
    clip = load_skeleton_clip(args.file, args.asf)
    config = HumanoidConfig(preset=args.preset)
    if args.mass is not None:
        if not args.mass > 0:
            raise CommandError("--mass must be positive")
        config.total_mass_kg = args.mass
    hum = build(clip, config)
    info = hum.summary()
    if args.out:
        tmp = args.out + ".tmp"
        with open(tmp, "w") as f:
            f.write(hum.to_xml())
        os.replace(tmp, args.out)
        info["xml"] = args.out
    if args.json:
        print(json.dumps(info))
        return 0
    print(f"humanoid   preset {info['preset']}: {info['nbody'] - 1} bodies, {info['hinges']} hinges, "
          f"nq {info['nq']}, nv {info['nv']}, nu {info['nu']}")
    print(f"mass       {info['mass_kg']:.1f} kg, height {info['height_m']:.3f} m, timestep {info['timestep_s']:.5f} s")
    for b in info["bodies"]:
        merged = f" (+{b['merged']} merged)" if b["merged"] else ""
        print(f"  {b['name']:<24} {b['role']:<9} {b['hinges']} hinges{merged}")
    if args.out:
        print(f"wrote {args.out}")
    return 0
