"""A crowd's synthesis worker (no bpy; runs with the training Python): several seeds in one process.

    python -m rfc_blender.synth_many CONTROL_DIR --seconds S --seeds 1 2 3 --outs a.npz b.npz c.npz
        [--ray-address ADDR]

The same as `python -m core synthesize` once per seed (core.synthesis.synthesize and
save_result), but the interpreter, torch and mujoco start, and the synthesizer loads, once
for all of them: at 60 s per character the start-up was a third of a character's synthesis.
With --ray-address (auto, HOST:6379, ray://HOST:10001) the seeds run as Ray tasks over the
cluster instead (core.synthesis.ray_crowd) and this process only writes their results.
After each seed it prints one line `RFC_SYNTH {"seed", "out", "frames", "falls", "wall_s",
"realtime_factor"}` (or `RFC_SYNTH_ERROR {"seed", "error"}` and goes on with the next),
which SynthPool reads; with Ray the lines come in the order the seeds finish.
"""
import argparse
import json
import sys
import time


def _local_runs(job_dir, seconds, seeds):
    from core.synthesis.synthesize import load_synthesizer, synthesize

    synthesizer = load_synthesizer(job_dir)
    for seed in seeds:
        try:
            yield seed, synthesize(synthesizer, seconds, seed)
        except Exception as e:  # one bad seed must not lose the others
            yield seed, e


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m rfc_blender.synth_many")
    p.add_argument("job_dir")
    p.add_argument("--seconds", type=float, required=True)
    p.add_argument("--seeds", type=int, nargs="+", required=True)
    p.add_argument("--outs", nargs="+", required=True)
    p.add_argument("--ray-address", help="run the seeds as Ray tasks on this cluster")
    args = p.parse_args(argv)
    if len(args.seeds) != len(args.outs):
        p.error("give one --outs file per seed")
    if len(set(args.seeds)) != len(args.seeds):
        p.error("the seeds must differ (each names its result)")
    from core.synthesis.synthesize import save_result

    outs = dict(zip(args.seeds, args.outs))
    if args.ray_address:
        from core.synthesis.ray_crowd import synthesize_on_ray

        runs = synthesize_on_ray(args.job_dir, args.seconds, args.seeds, address=args.ray_address)
    else:
        runs = _local_runs(args.job_dir, args.seconds, args.seeds)
    failed, t0 = 0, time.perf_counter()
    for seed, run in runs:
        try:
            if isinstance(run, Exception):
                raise run
            save_result(run, outs[seed])
        except Exception as e:
            failed += 1
            print("RFC_SYNTH_ERROR " + json.dumps({"seed": seed, "error": f"{type(e).__name__}: {e}"}), flush=True)
            continue
        now = time.perf_counter()
        print("RFC_SYNTH " + json.dumps({"seed": seed, "out": outs[seed], "frames": int(run["qpos"].shape[0]),
                                         "falls": int(run["falls"]), "wall_s": round(now - t0, 3),
                                         "realtime_factor": round(run["realtime_factor"], 1)}), flush=True)
        t0 = now
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
