"""`python -m core demo [--minutes M] [--out DIR] [--synthetic]`: the engine end to end.

Loads the paper's ballet clip (CMU 05_06 on subject 08's skeleton) shipped in the
repository's `examples/`, or, when that is absent (the extension zip does not ship it) or
with --synthetic, a walk that it writes itself; builds the 38-DoF
humanoid, turns the clip into its 30 Hz reference and replays it kinematically in MuJoCo
(printing how exactly it matches the parser), then trains an RFC-Implicit policy for a
few minutes in DIR/job, evaluates it and prints the metrics.
"""
import json
import os
import subprocess
import sys
import time

from ..mocap import load
from ..mocap.synthetic import write_walk_bvh

POLICY_HZ = 30
EXAMPLES = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "examples")
"""The repository's examples/ folder (beside core/): the demo clip, CMU 05_06 with subject 08's ASF."""
DEMO_AMC, DEMO_ASF = "05_06.amc", "08.asf"
DEMO_SETTINGS = {"env": {"residual_log_std": -1.0, "residual_log_std_played": -1.6, "residual_max_lift": None}}
"""The demo's job settings on the ballet clip (docs/quality-history.md): explore the residual force
widely until an evaluation plays the clip whole, with no cap on its lift. With the defaults
05_06 stalls at its leap (frames 112-122) until 5-7 minutes; so it plays whole within the
demo's 3 minutes (both cores, seed 0: from 2.1 min, 80 mm at 3), leaning on the residual
force for about a third of body weight. With the default lift cap (0.2 of body weight) it
fell at frame 119 at 3 minutes (0.65 M samples): the leap is carried by the force that soon,
so the demo leaves it uncapped. Not the default: at 10 minutes both cost residual force."""
DEMO_OVERTIME = 2.5
"""The ballet demo trains on, up to this many times its minutes, while no evaluation has
played the clip whole (Budget.max_minutes): a demo that ends in a fall shows a first-time user
nothing. On session 17's machine, half as fast as session 13's (0.34 M samples in 3 minutes on
both cores, against 0.66 M), the 3-minute evaluation fell at frame 125 of 222; it played the
clip whole at 5:16 (0.59 M samples, 90 / 55 mm)."""


def demo_budget(minutes):
    """The ballet demo's budget settings: `minutes`, and overtime until it plays the clip whole."""
    return {"minutes": float(minutes), "max_minutes": DEMO_OVERTIME * float(minutes)}


def add_parser(subparsers):
    p = subparsers.add_parser("demo", help="clip -> humanoid -> reference -> a few minutes of training -> metrics")
    p.add_argument("--synthetic", action="store_true", help="use the synthetic walk instead of examples/05_06.amc")
    p.add_argument("--minutes", type=float, default=3.0, help="training budget (default 3)")
    p.add_argument("--out", default="demo_out", help="output folder (default demo_out)")


def demo_clip(out, synthetic=False, examples=EXAMPLES):
    """(clip file, asf or None, description): examples/05_06.amc on 08.asf, else a generated walk.

    The clip comes from the repository, never from ../shared, so a fresh clone trains on
    the same real ballet clip everywhere; the walk is for a tree without examples/ (the
    installed extension) and for tests (synthetic=True).
    """
    amc, asf = os.path.join(examples, DEMO_AMC), os.path.join(examples, DEMO_ASF)
    if not synthetic and os.path.isfile(amc) and os.path.isfile(asf):
        return amc, asf, "CMU 05_06 (ballet) on subject 08's skeleton, as in the RFC paper (examples/)"
    path = write_walk_bvh(os.path.join(out, "synthetic_walk.bvh"), frames=240)
    why = "--synthetic" if synthetic else f"{os.path.join(examples, DEMO_AMC)} not found"
    return path, None, f"synthetic walk ({why})"


def run(args):
    import mujoco
    import numpy as np

    from ..humanoid import build
    from ..reference import make_reference

    os.makedirs(args.out, exist_ok=True)
    path, asf, what = demo_clip(args.out, args.synthetic)
    t0 = time.perf_counter()
    clip = load(path, asf=asf)
    t_load = time.perf_counter() - t0
    print(f"clip       {what}: {clip.frames} frames at {clip.fps:g} fps, {clip.height_m():.2f} m tall")
    for preset in ("full", "auto"):
        hum = build(clip, preset=preset)
        t0 = time.perf_counter()
        ref = make_reference(clip, hum)
        t_ref = time.perf_counter() - t0
        model, data = hum.model, mujoco.MjData(hum.model)
        target = clip.resample(POLICY_HZ).joint_positions()[:, hum.source_joints] + np.array([0, 0, ref.z_shift_m])
        t0, err = time.perf_counter(), 0.0
        for t in range(ref.frames):
            data.qpos[:] = ref.qpos[t]
            mujoco.mj_kinematics(model, data)
            err = max(err, float(np.linalg.norm(data.xpos[hum.body_ids] - target[t], axis=1).max()))
        fps = ref.frames / (time.perf_counter() - t0)
        s = hum.summary()
        print(f"humanoid   {s['preset']:4s}: {s['nbody'] - 1} bodies, nq {s['nq']}, nv {s['nv']}, {s['mass_kg']:.0f} kg; "
              f"reference {ref.frames} frames in {t_ref * 1000:.0f} ms (load {t_load * 1000:.0f} ms); "
              f"replay {fps:.0f} frames/s, max joint error vs parser {err * 1000:.2f} mm")
    job = os.path.join(args.out, "job")
    config = os.path.join(args.out, "demo_config.json")
    with open(config, "w") as f:
        json.dump({"clip": os.path.abspath(path), **({"asf": os.path.abspath(asf), **DEMO_SETTINGS} if asf else {})},
                  f, indent=1)
    budget = demo_budget(args.minutes) if asf else {"minutes": args.minutes}
    cmd = [sys.executable, "-m", "core", "train", config, "--job-dir", job] + [
        f"--{k.replace('_', '-')}={v}" for k, v in budget.items()]
    if os.path.exists(os.path.join(job, "checkpoint.pt")):
        cmd.append("--resume")
    overtime = f" (up to {budget['max_minutes']:g} while it has not played the clip whole)" if asf else ""
    print(f"training   RFC-Implicit for {args.minutes:g} min{overtime} in {job} ...", flush=True)
    subprocess.run(cmd, check=True)
    out = subprocess.run([sys.executable, "-m", "core", "evaluate", job, "--json"], check=True, capture_output=True,
                         text=True).stdout
    print("metrics   ", json.dumps(json.loads(out.strip().splitlines()[-1]), indent=1))
    return 0
