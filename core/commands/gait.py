"""`python -m core gait (FILES... | --model JOB_DIR) [--json]`: the gait figures of mocap clips,
measured with the ruler of `synthesize --json` (core.synthesis.gait), so that a synthesizer's
walk can be compared with the data it learned from."""
import json

from ..synthesis.gait import FIGURES, SLIP


def add_parser(subparsers):
    p = subparsers.add_parser("gait", help="gait figures of mocap clips (speed, turning, skating, stance)",
                              description="Speed, net turning, yaw rate, foot skating and left/right stance of "
                                          "motion files, per clip and pooled over clips (weighted by length), "
                                          "as `synthesize --json` measures a synthesis.")
    p.add_argument("clips", nargs="*", help="motion files or glob patterns (one skeleton)")
    p.add_argument("--model", metavar="JOB_DIR",
                   help="instead of files: the clips a train-kinematic or train-dual job (or a synthesizer "
                        "folder with kinematic/) learned from, converted as it saw them")
    p.add_argument("--asf", help="ASF skeleton of .amc clips")
    p.add_argument("--fps", type=float, default=30.0, help="rate the clips are resampled to (the policy's)")
    p.add_argument("--json", action="store_true", help="print the figures as JSON")


def model_forecaster(job_dir):
    """The trained forecaster of a kinematic job, a dual job or a synthesizer folder."""
    import os

    from ..kinematic.models import load_forecaster
    from ..synthesis.job import load_dual_job

    if os.path.exists(os.path.join(job_dir, "kinematic", "model.pt")):
        job_dir = os.path.join(job_dir, "kinematic")
    elif not os.path.exists(os.path.join(job_dir, "model.pt")):
        job_dir = load_dual_job(job_dir).kinematic_dir
    return load_forecaster(job_dir)


def model_clips(job_dir):
    """ClipData of the clips a kinematic job, a dual job or a synthesizer folder learned from."""
    from ..kinematic.model_data import model_clips as forecaster_clips

    return forecaster_clips(model_forecaster(job_dir))


def measure(data):
    """(per-clip rows, pooled figures) of a ClipData."""
    from ..synthesis.gait import clip_run, gait_figures, pooled

    rows = []
    for name, q in zip(data.names, data.qpos):
        rows.append(dict(clip=name, frames=int(q.shape[0]),
                         **gait_figures(clip_run(data.humanoid, q, data.fps), data.humanoid)))
    return rows, dict(clips=len(rows), frames=sum(r["frames"] for r in rows),
                      **pooled(rows, [r["frames"] for r in rows]))


def run(args):
    from ..cli import CommandError
    from ..kinematic.dataset import expand_clips, load_clips

    if args.model:
        data = model_clips(args.model)
    elif args.clips:
        data = load_clips(expand_clips(args.clips), args.asf, args.fps)
    else:
        raise CommandError("give motion files (or --model JOB_DIR)")
    rows, total = measure(data)
    if args.json:
        print(json.dumps({"clips": rows, "pooled": total}))
        return 0
    cols = ("frames",) + FIGURES + ((SLIP,) if SLIP in total else ())
    print(f"{'clip':14s} " + " ".join(f"{c[:16]:>16s}" for c in cols))
    for r in rows + [dict(total, clip=f"all ({total['clips']})")]:
        print(f"{r['clip'][:14]:14s} " + " ".join(f"{r[c]:16.3f}" if c != "frames" else f"{r[c]:16d}" for c in cols))
    return 0
