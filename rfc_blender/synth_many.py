"""A crowd's synthesis worker (no bpy; runs with the training Python): several seeds in one process.

    python -m rfc_blender.synth_many CONTROL_DIR --seconds S --seeds 1 2 3 --outs a.npz b.npz c.npz

The same as `python -m core synthesize` once per seed (core.synthesis.synthesize and
save_result), but the interpreter, torch and mujoco start once for all of them: at 60 s per
character the start-up was a third of a character's synthesis. After each seed it prints one
line `RFC_SYNTH {"seed", "out", "frames", "falls", "wall_s", "realtime_factor"}` (or
`RFC_SYNTH_ERROR {"seed", "error"}` and goes on with the next), which SynthPool reads.
"""
import argparse
import json
import sys
import time


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m rfc_blender.synth_many")
    p.add_argument("job_dir")
    p.add_argument("--seconds", type=float, required=True)
    p.add_argument("--seeds", type=int, nargs="+", required=True)
    p.add_argument("--outs", nargs="+", required=True)
    args = p.parse_args(argv)
    if len(args.seeds) != len(args.outs):
        p.error("give one --outs file per seed")
    from core.synthesis.synthesize import save_result, synthesize

    failed = 0
    for seed, out in zip(args.seeds, args.outs):
        t0 = time.perf_counter()
        try:
            run = synthesize(args.job_dir, args.seconds, seed)
            save_result(run, out)
        except Exception as e:  # one bad seed must not lose the others
            failed += 1
            print("RFC_SYNTH_ERROR " + json.dumps({"seed": seed, "error": f"{type(e).__name__}: {e}"}), flush=True)
            continue
        print("RFC_SYNTH " + json.dumps({"seed": seed, "out": out, "frames": int(run["qpos"].shape[0]),
                                         "falls": int(run["falls"]), "wall_s": round(time.perf_counter() - t0, 3),
                                         "realtime_factor": round(run["realtime_factor"], 1)}), flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
