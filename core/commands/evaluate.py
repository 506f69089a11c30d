"""`python -m core evaluate DIR [--json]`: play the trained policy over the clip, write result.npz and metrics.json."""
import json
import os


def add_parser(subparsers):
    p = subparsers.add_parser("evaluate", help="play a job's policy from the first frame and measure it",
                              description="Plays the deterministic policy over the whole clip; writes result.npz "
                                          "and metrics.json (mpjpe_mm, success, residual forces...) in DIR.")
    p.add_argument("job_dir", metavar="DIR")
    p.add_argument("--json", action="store_true", help="print the metrics as JSON")


def run(args):
    from ..cli import CommandError
    from ..evaluate import evaluate_job

    for name in ("config.json", "policy.pt"):
        if not os.path.exists(os.path.join(args.job_dir, name)):
            raise CommandError(f"{args.job_dir}: no {name} (is this a trained job directory?)")
    _, metrics = evaluate_job(args.job_dir)
    if args.json:
        print(json.dumps(metrics))
    else:
        for k, v in metrics.items():
            print(f"{k:34s} {v}")
    return 0
