"""`python -m core synthesize DIR --seconds S --seed N --out result.npz [--mean-action] [--json]`."""
import json
import os


def add_parser(subparsers):
    p = subparsers.add_parser("synthesize", help="play kinematic + control policy for any length (new motion)",
                              description="Never-ending motion from a dual-policy job: writes result.npz in the "
                                          "layout of `evaluate`, so the same bake applies.")
    p.add_argument("job_dir", metavar="DIR", help="a train-dual job directory")
    p.add_argument("--seconds", type=float, default=60.0)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True, help="result .npz to write")
    p.add_argument("--mean-action", action="store_true",
                   help="play the control policy's mean action (default: sample it, as in training: fewer falls)")
    p.add_argument("--json", action="store_true", help="print the figures as JSON")


def run(args):
    from ..cli import CommandError
    from ..synthesis.gait_eval import run_figures
    from ..synthesis.synthesize import save_result, synthesize

    if not os.path.exists(os.path.join(args.job_dir, "policy.pt")):
        raise CommandError(f"{args.job_dir}: no policy.pt (train it with python -m core train-dual)")
    if not args.seconds > 0:
        raise CommandError("--seconds must be positive")
    import torch

    # One character's networks run on batches of one: more threads only wait on each other
    # (on a loaded 2-core machine a 5 s synthesis took 23 s with 2 torch threads, 0.4 s with 1).
    torch.set_num_threads(1)
    run_ = synthesize(args.job_dir, args.seconds, args.seed, mean_action=args.mean_action)
    save_result(run_, args.out)
    figures = {**run_figures(run_), "seconds": args.seconds, "out": args.out}
    print(json.dumps(figures) if args.json else "\n".join(f"{k:16s} {v}" for k, v in figures.items()))
    return 0
