"""`python -m core train (CONFIG.json | --clip FILE [--asf ASF]) --job-dir DIR [options] [--resume]`."""
import json
import os

from ..envs.config import REWARD_PRESETS
from ..sampling.cli_flags import add_sampling_flags, apply_sampling_flags
from ..jobs.cli_flags import add_warm_start_flags


def add_parser(subparsers):
    p = subparsers.add_parser("train", help="train an RFC imitation policy in a job directory",
                              description="Train a physics policy that imitates a clip (PPO, residual forces). "
                                          "SIGTERM saves a checkpoint and exits 0; --resume continues.")
    p.add_argument("config", nargs="?", help="job config JSON (see core/training.py); flags override it")
    p.add_argument("--clip", help="motion file (.bvh, .amc, exported .npz) when no CONFIG is given")
    p.add_argument("--asf", help="ASF skeleton of an .amc")
    p.add_argument("--mode", choices=("off", "implicit", "explicit"), help="residual forces (default implicit)")
    p.add_argument("--explicit-bodies", help="comma-separated bodies for explicit residual forces")
    p.add_argument("--samples", type=int, help="budget in environment steps")
    p.add_argument("--minutes", type=float, help="budget in minutes of training")
    p.add_argument("--iterations", type=int, help="budget in PPO iterations")
    p.add_argument("--max-minutes", type=float,
                   help="with --minutes: train on, up to this many minutes, while no evaluation has played the "
                        "clip whole")
    p.add_argument("--preset", choices=("fast", "paper"), help="PPO preset (default fast)")
    p.add_argument("--reward", choices=tuple(REWARD_PRESETS),
                   help="reward preset (default ballet: the paper's plus the root's floor position; "
                        "ballet-paper: exactly the paper's)")
    p.add_argument("--envs", type=int, help="environments stepped together")
    p.add_argument("--threads", type=int, help="threads stepping the simulation")
    p.add_argument("--seed", type=int)
    add_sampling_flags(p)
    p.add_argument("--job-dir", required=True, help="where the config, progress, checkpoints and policy go")
    p.add_argument("--resume", action="store_true", help="continue the job in --job-dir from its last checkpoint")
    add_warm_start_flags(p)
    p.add_argument("--print-config", action="store_true", help="print the fully resolved config and exit")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stdout")


def raw_config(args):
    """(config dict, saved): from CONFIG, or the job's saved config on --resume (saved True),
    and the flags on top."""
    from ..cli import CommandError

    saved = os.path.join(args.job_dir, "config.json")
    base, from_saved = None, False
    if args.config:
        with open(args.config) as f:
            try:
                raw = json.load(f)
            except json.JSONDecodeError as e:
                raise CommandError(f"{args.config}, line {e.lineno}: not valid JSON ({e.msg})") from None
        base = os.path.dirname(os.path.abspath(args.config))
    elif args.resume and os.path.exists(saved) and not args.clip:
        from ..jobs.files import read_json

        raw, from_saved = read_json(saved), True  # a damaged one: JobFileError naming it and the line
    elif args.clip:
        raw = {"clip": args.clip}
    else:
        raise CommandError("give a CONFIG.json or --clip FILE (or --resume in an existing job)")
    raw = dict(raw)
    if args.clip:
        raw["clip"] = os.path.abspath(args.clip)
    if args.asf:
        raw["asf"] = os.path.abspath(args.asf)
    if base:
        for k in ("clip", "asf"):
            if raw.get(k):
                raw[k] = os.path.abspath(os.path.join(base, raw[k]))
    env = dict(raw.get("env") or {})
    if args.mode:
        env["residual_mode"] = args.mode
    if args.explicit_bodies:
        env["explicit_bodies"] = [b.strip() for b in args.explicit_bodies.split(",") if b.strip()]
    if args.envs:
        env["num_envs"] = args.envs
    if args.threads:
        env["num_threads"] = args.threads
    raw["env"] = env
    budget = {k: v for k, v in (("samples", args.samples), ("minutes", args.minutes), ("iterations", args.iterations),
                                ("max_minutes", args.max_minutes)) if v}
    if budget:
        raw["budget"] = budget
    apply_sampling_flags(raw, args)
    if args.preset:
        raw["ppo_preset"] = args.preset
    if args.reward:
        raw["reward_preset"] = args.reward
    if args.seed is not None:
        raw["seed"] = args.seed
        raw["ppo"] = {**(raw.get("ppo") or {}), "seed": args.seed}
    return raw, from_saved


def run(args):
    from ..jobs.lock import JobLock
    from ..training import build_problem_with_repairs, resolve

    raw, saved = raw_config(args)
    job = resolve(raw, saved=saved)
    if args.print_config:
        print(json.dumps(job.to_dict(), indent=2))
        return 0
    clip, hum, ref, repairs = build_problem_with_repairs(job)  # every input checked before the job dir is touched
    os.makedirs(args.job_dir, exist_ok=True)
    with JobLock(args.job_dir):  # a second worker on this job stops here, before it writes anything
        return _train(args, job, hum, ref, repairs)


def _train(args, job, hum, ref, repairs):
    """Write the job's files and train (the job is locked, see run)."""
    from ..jobs import run_training
    from ..jobs.curriculum import ResidualCurriculum
    from ..training import env_shards, job_evaluator

    write_job_files(args.job_dir, job, hum, ref, repairs)
    if repairs and not args.quiet:
        joints = sorted({r.joint for r in repairs})
        print(f"repaired {len(repairs)} glitch(es) of the clip in {', '.join(joints)} "
              f"(joints turning faster than {job.repair.max_joint_speed_deg_s:g} deg/s; see repairs.json)", flush=True)

    def on_iteration(rec):
        if args.quiet:
            return
        print(f"iter {rec['iteration']:4d}  samples {rec['samples']:8d}  return {rec.get('imitation_return') or 0:.3f}  "
              f"len {rec.get('episode_len') or 0:6.1f}  {rec.get('steps_per_s') or 0:7.0f} steps/s  "
              f"eta {rec.get('eta_s') or 0:6.0f} s", flush=True)
        if "eval" in rec:
            print(f"  eval: {eval_line(rec['eval'])}", flush=True)

    result = run_training(env_shards(job, hum, ref), job.ppo, job.budget, args.job_dir, resume=args.resume,
                          job_config=job.identity(), on_iteration=on_iteration, sampler=job.sampler,
                          init_from=args.init_from, init_policy=args.init_policy,
                          evaluate=job_evaluator(job, hum, ref),
                          eval_interval_s=job.evaluation.interval_s,
                          curriculum=ResidualCurriculum.of_reward(job.reward, played_log_std(job, hum, ref)))
    if not args.quiet:
        print(f"{result.state}: {result.iteration} iterations, {result.samples} samples, {result.elapsed_s:.0f} s")
    return 0


def played_log_std(job, hum, ref):
    """(act_dim,) the log std a job explores with once it has played its clip whole
    (env.residual_log_std_played), or None when it does not switch."""
    if job.env.residual_log_std_played is None:
        return None
    from ..training import make_env

    return make_env(job, hum, ref, num_envs=1, num_threads=1).action_log_std(job.ppo.log_std, played=True)


def eval_line(e):
    """One evaluation record as a line for people."""
    played = "success" if e["success"] else f"off the clip at frame {e['frames_tracked']}"
    return (f"{played}, MPJPE {e['mpjpe_mm']:.0f} mm (root-relative {e['mpjpe_root_mm']:.0f} mm), residual force "
            f"{100 * e['residual_force_body_weight_ratio']:.0f} % of body weight{'  [best]' if e.get('best') else ''}")


def write_job_files(job_dir, job, hum, ref, repairs=()):
    """config.json, humanoid.xml, reference.npz and repairs.json (the clip's repaired glitches),
    each written atomically."""
    from ..jobs.files import atomic_write, write_json

    write_json(os.path.join(job_dir, "config.json"), job.to_dict())
    write_json(os.path.join(job_dir, "repairs.json"), [r.to_dict() for r in repairs])
    xml = hum.to_xml()
    atomic_write(os.path.join(job_dir, "humanoid.xml"), lambda f: f.write(xml), mode="w")
    atomic_write(os.path.join(job_dir, "reference.npz"), ref.save)
