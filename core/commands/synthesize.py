"""`python -m core synthesize DIR --seconds S --seed N --out result.npz [--mean-action] [--json]
[--candidates K] [--speed M_S] [--max-tempo T] [--run-guard M] [--straighten G]`."""
import json
import os

from ..synthesis.steering import (DEFAULT_CANDIDATES, DEFAULT_MAX_TEMPO, DEFAULT_RUN_GUARD_M, DEFAULT_STRAIGHTEN,
                                  MAX_TEMPO_LIMIT, RUN_GUARD_LIMIT_M, STRAIGHTEN_LIMIT)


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
    p.add_argument("--candidates", type=int, default=None, metavar="K",
                   help="forecasts drawn per segment, the one nearest --speed played (default "
                        f"{DEFAULT_CANDIDATES}; 1: the kinematic policy's single draw)")
    p.add_argument("--max-tempo", type=float, default=None, metavar="T",
                   help="play a chosen forecast slower than --speed up to T times as fast (default "
                        f"{DEFAULT_MAX_TEMPO:g}; 1: as drawn; with --candidates 1, the paper's synthesis)")
    p.add_argument("--speed", type=float, default=None, metavar="M_S",
                   help="speed to steer toward, m/s (default: the training clips' median)")
    p.add_argument("--run-guard", type=float, default=None, metavar="M",
                   help="a running character whose root sinks to within M metres of the fall line slows to "
                        f"a walk instead of falling (default {DEFAULT_RUN_GUARD_M:g}; 0: off)")
    p.add_argument("--straighten", type=float, default=None, metavar="G",
                   help="turn each forecast G times the character's recent mean turning less, against a steady "
                        f"drift (default {DEFAULT_STRAIGHTEN:g}, which halves the bundled model's; 0: off)")


def run(args):
    from ..cli import CommandError
    from ..synthesis.gait_eval import run_figures
    from ..synthesis.synthesize import load_synthesizer, save_result, synthesize

    if not os.path.exists(os.path.join(args.job_dir, "policy.pt")):
        raise CommandError(f"{args.job_dir}: no policy.pt (train it with python -m core train-dual)")
    if not args.seconds > 0:
        raise CommandError("--seconds must be positive")
    if args.candidates is not None and args.candidates < 1:
        raise CommandError(f"--candidates must be at least 1, got {args.candidates}")
    if args.speed is not None and not args.speed >= 0:
        raise CommandError(f"--speed must be a speed >= 0 m/s, got {args.speed}")
    if args.max_tempo is not None and not 1 <= args.max_tempo <= MAX_TEMPO_LIMIT:
        raise CommandError(f"--max-tempo must be from 1 to {MAX_TEMPO_LIMIT:g}, got {args.max_tempo}")
    if args.run_guard is not None and not 0 <= args.run_guard <= RUN_GUARD_LIMIT_M:
        raise CommandError(f"--run-guard must be a margin from 0 (off) to {RUN_GUARD_LIMIT_M:g} m, got {args.run_guard}")
    if args.straighten is not None and not 0 <= args.straighten <= STRAIGHTEN_LIMIT:
        raise CommandError(f"--straighten must be a gain from 0 (off) to {STRAIGHTEN_LIMIT:g}, got {args.straighten}")
    import torch

    # One character's networks run on batches of one: more threads only wait on each other
    # (on a loaded 2-core machine a 5 s synthesis took 23 s with 2 torch threads, 0.4 s with 1).
    torch.set_num_threads(1)
    synthesizer = load_synthesizer(args.job_dir, candidates=args.candidates, speed_m_s=args.speed,
                                   max_tempo=args.max_tempo, run_guard_m=args.run_guard, straighten=args.straighten)
    run_ = synthesize(synthesizer, args.seconds, args.seed, mean_action=args.mean_action)
    save_result(run_, args.out)
    humanoid = synthesizer.problem.humanoid
    figures = {**run_figures(run_, humanoid.mass_kg, humanoid), "seconds": args.seconds, "out": args.out}
    print(json.dumps(figures) if args.json else "\n".join(f"{k:16s} {v}" for k, v in figures.items()))
    return 0
