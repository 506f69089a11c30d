"""Crowd speed: synthesize and bake K characters x S seconds from one rig (bpy module).

    .venv/bin/python bench/bench_crowd.py [--job-dir SYNTH_JOB | --bundled] [--count 50] [--seconds 60] [--workers N]

The issue's figure is 50 characters x 60 s; `--count 10 --seconds 20` is a quicker run.
Without --job-dir a tiny motion synthesizer is trained first on 4 Bandai clips (a few
seconds per stage: the motion is not good, the timing is what it measures, since a
synthesis step costs the same whatever the weights). The rig is the first clip imported
with its mannequin. Prints the wall time of the whole crowd, its synthesis and bake parts,
the per-character synthesis speed (simulated s per wall s, one process each, mean over the
characters) and the crowd's throughput (simulated character-seconds per wall second with
`--workers` processes in parallel).

On this machine (2 CPUs shared with other work, tiny synthesizer, 22-bone Bandai rig with an
18-mesh mannequin, 2 workers), 2026-12-13:
    50 x 60 s: 296 s wall (5.9x real time per character in the simulation loop; bake 24 s,
               0.49 s per character, 13.9 M keys); 392 s with one process per character
    10 x 20 s: 19 s wall
"""
import argparse
import json
import os
import pathlib
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
os.environ.setdefault("BLENDER_USER_RESOURCES", tempfile.mkdtemp(prefix="rfc_bench_"))
sys.path.insert(0, str(ROOT))
BANDAI = ROOT.parent / "shared" / "mocap" / "bandai" / "dataset-2_normal"
CLIPS = ["dataset-2_walk_normal_001.bvh", "dataset-2_walk_normal_002.bvh", "dataset-2_walk-turn-right_normal_004.bvh",
         "dataset-2_walk-turn-right_normal_003.bvh"]


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--job-dir", default="", help="a trained train-synth job (default: train a tiny one)")
    p.add_argument("--bundled", action="store_true",
                   help="the synthesizer the add-on ships (models/cmu_locomotion) and its imported rig")
    p.add_argument("--count", type=int, default=50)
    p.add_argument("--seconds", type=float, default=60.0)
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    p.add_argument("--layout", default="scatter")
    args = p.parse_args()

    import bpy

    import rfc_blender
    from rfc_blender import jobs, prefs, synthesis
    from rfc_blender.batch import TINY_SYNTH

    rfc_blender.register()
    prefs.FALLBACK.python_path = sys.executable
    work = tempfile.mkdtemp(prefix="rfc_crowd_")
    prefs.FALLBACK.jobs_dir = work
    clips = [str(BANDAI / c) for c in CLIPS]
    if args.bundled:
        from rfc_blender import bundled

        job_dir = bundled.synthesizers()["cmu_locomotion"]
        rig = synthesis.rig_for(bpy.context, job_dir, None, sys.executable)
    else:
        assert bpy.ops.rfc.import_bvh(filepath=clips[0]) == {"FINISHED"}
        rig = bpy.context.object
        job_dir = args.job_dir
    if not job_dir:
        t = time.perf_counter()
        info = synthesis.start_training(bpy.context, clips=clips, iterations=2, overrides=TINY_SYNTH,
                                        job_dir=os.path.join(work, "synth"))
        jobs.wait(info, timeout_s=600)
        assert info.state == jobs.DONE, info.message
        print(f"trained a tiny synthesizer in {time.perf_counter() - t:.1f} s ({info.job_dir})", flush=True)
        job_dir = info.job_dir
    side = max(10.0, 2.5 * args.count ** 0.5 * 1.6)
    crowd = synthesis.CrowdBake(bpy.context, job_dir, rig, args.count, args.seconds, layout=args.layout, spacing=2.0,
                                area=(side, side), facing="random", seed=0, workers=args.workers)
    crowd.run(on_progress=lambda c: print(f"  {c.status_text()}", flush=True) if len(c.pool.finished) % 5 == 0 else None)
    fig = crowd.summary()
    keys = sum(len(fc.keyframe_points) for a in crowd.characters if a is not None
               for fc in rfc_blender.anim_compat.object_fcurves(a))
    print(f"crowd of {args.count} x {args.seconds:g} s ({len(rig.data.bones)} bones, "
          f"{len(synthesis.rig_meshes(rig))} meshes each), {crowd.workers} synthesis workers on {os.cpu_count()} CPUs:")
    print(f"  total            {fig['wall_s']:.1f} s wall (synthesis in parallel with baking)")
    per_task = [args.seconds / t["wall_s"] for t in crowd.pool.finished if t.get("wall_s")]
    fig["realtime_incl_startup"] = round(sum(per_task) / max(1, len(per_task)), 1)
    print(f"  synthesis        {fig['synthesis_s']:.1f} s of worker time; per character "
          f"{fig['mean_realtime_factor']}x real time in the simulation loop, "
          f"{fig['realtime_incl_startup']}x counting the process start-up")
    print(f"  bake             {fig['bake_s']:.1f} s in Blender ({keys:,} keys, "
          f"{fig['bake_s'] / max(1, fig['characters']):.2f} s per character)")
    print(f"  crowd throughput {fig['crowd_realtime_factor']} character-seconds per wall second")
    print("RESULT " + json.dumps(dict(fig, count=args.count, keys=keys)))


if __name__ == "__main__":
    main()
    from rfc_blender import anim_compat

    anim_compat.exit_process(0)
