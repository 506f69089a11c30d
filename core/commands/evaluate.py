"""`python -m core evaluate DIR [--json]`: play the trained policy over the clip, write result.npz and metrics.json."""
import json
import os


def add_parser(subparsers):
    p = subparsers.add_parser("evaluate", help="play a job's policy from the first frame and measure it",
                              description="Plays the deterministic policy over the whole clip; writes result.npz "
                                          "and metrics.json (mpjpe_mm, success, residual forces...) in DIR.")
    p.add_argument("job_dir", metavar="DIR")
    p.add_argument("--json", action="store_true", help="print the metrics as JSON")
    p.add_argument("--policy", choices=("auto", "best", "last"), default="auto",
                   help="best: the best policy evaluated while training (best.pt); last: policy.pt; "
                        "auto (default): best when there is one, so a job still training can be baked")


def run(args):
    from ..cli import CommandError
    from ..evaluate import evaluate_job

    from ..jobs import policy_file

    if not os.path.exists(os.path.join(args.job_dir, "config.json")):
        raise CommandError(f"{args.job_dir}: no config.json (is this a trained job directory?)")
    try:
        policy_file(args.job_dir, args.policy)
    except FileNotFoundError as e:
        raise CommandError(str(e)) from None
    _, metrics = evaluate_job(args.job_dir, args.policy)
    if args.json:
        print(json.dumps(metrics))
    else:
        for k, v in metrics.items():
            print(f"{k:34s} {v}")
    return 0
