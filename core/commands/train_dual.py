"""`python -m core train-dual (CONFIG.json | --kinematic DIR) --job-dir DIR [...] [--resume]`."""
import json
import os

from ..sampling.cli_flags import add_sampling_flags, apply_sampling_flags
from ..jobs.cli_flags import add_warm_start_flags


def add_parser(subparsers):
    p = subparsers.add_parser("train-dual", help="train the control policy of dual-policy control (Alg. 1)",
                              description="Train an RFC policy that tracks a kinematic policy's forecasts from "
                                          "the simulated past (n segments per episode).")
    p.add_argument("config", nargs="?", help="job config JSON (see core/synthesis/job.py; a relative "
                                             "'kinematic' in it is taken from --job-dir)")
    p.add_argument("--kinematic", help="a trained kinematic policy's job dir (python -m core train-kinematic)")
    p.add_argument("--mode", choices=("off", "implicit", "explicit"))
    p.add_argument("--segments", type=int, help="forecasts per training episode (default 5)")
    p.add_argument("--action-base", choices=("reference", "fixed"),
                   help="reference: u = q_hat + du (the paper's additive action, default); fixed: the Table 2 ablation")
    p.add_argument("--minutes", type=float)
    p.add_argument("--iterations", type=int)
    p.add_argument("--samples", type=int)
    p.add_argument("--envs", type=int)
    p.add_argument("--threads", type=int)
    p.add_argument("--seed", type=int)
    add_sampling_flags(p)
    p.add_argument("--job-dir", required=True)
    p.add_argument("--resume", action="store_true")
    add_warm_start_flags(p)
    p.add_argument("--quiet", action="store_true")


def run(args):
    from ..cli import CommandError
    from ..jobs import run_training
    from ..jobs.curriculum import ResidualCurriculum
    from ..jobs.files import read_json, write_json
    from ..synthesis.gait_eval import gait_evaluator, gait_quality_key
    from ..synthesis.job import build_dual, dual_env_shards, resolve_dual

    saved = os.path.join(args.job_dir, "config.json")
    from_saved = False
    if args.config:
        with open(args.config) as f:
            raw = json.load(f)
    elif args.resume and os.path.exists(saved) and not args.kinematic:
        raw, from_saved = read_json(saved), True
    elif args.kinematic:
        raw = {"kinematic": args.kinematic}
    else:
        raise CommandError("give a CONFIG.json or --kinematic DIR (or --resume in an existing job)")
    if args.kinematic:
        raw["kinematic"] = os.path.abspath(args.kinematic)
    env = dict(raw.get("env") or {})
    for key, value in (("residual_mode", args.mode), ("num_envs", args.envs), ("num_threads", args.threads),
                       ("action_base", args.action_base)):
        if value:
            env[key] = value
    raw["env"] = env
    apply_sampling_flags(raw, args)
    if args.segments:
        raw["segments"] = args.segments
    budget = {k: v for k, v in (("minutes", args.minutes), ("iterations", args.iterations), ("samples", args.samples)) if v}
    if budget:
        raw["budget"] = budget
    if args.seed is not None:
        raw["seed"] = args.seed
        raw["ppo"] = {**(raw.get("ppo") or {}), "seed": args.seed}
    # a relative "kinematic" in a config is from the job folder, and stays relative (the flag's is from here)
    job = resolve_dual(raw, saved=from_saved, job_dir=args.job_dir)
    problem = build_dual(job)
    os.makedirs(args.job_dir, exist_ok=True)
    write_json(saved, job.to_dict())

    def on_iteration(rec):
        if not args.quiet:
            print(f"iter {rec['iteration']:4d}  samples {rec['samples']:8d}  return {rec.get('imitation_return') or 0:.3f}  "
                  f"len {rec.get('episode_len') or 0:6.1f}  eta {rec.get('eta_s') or 0:6.0f} s", flush=True)

    result = run_training(dual_env_shards(job, problem), job.ppo, job.budget, args.job_dir, resume=args.resume,
                          job_config=job.identity(), on_iteration=on_iteration, sampler=job.sampler,
                          init_from=args.init_from, init_policy=args.init_policy,
                          evaluate=gait_evaluator(job, problem, job.evaluation),
                          eval_interval_s=job.evaluation.interval_s, eval_key=gait_quality_key,
                          curriculum=ResidualCurriculum.of_reward(job.reward))
    if not args.quiet:
        print(f"{result.state}: {result.iteration} iterations, {result.samples} samples, {result.elapsed_s:.0f} s")
    return 0
