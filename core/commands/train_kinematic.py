"""`python -m core train-kinematic --clips GLOB_OR_FILES... --job-dir DIR [--model cvae|erd|aclstm] [budget] [--resume]`."""
import json
import os


def add_parser(subparsers):
    p = subparsers.add_parser("train-kinematic", help="train a kinematic motion forecaster (CVAE, ERD, acLSTM)",
                              description="Train the dual-policy's kinematic policy (CVAE) or a baseline forecaster "
                                          "on clips of one skeleton. SIGTERM saves a checkpoint and exits 0; "
                                          "--resume continues the numbering.")
    p.add_argument("--clips", nargs="+", help="motion files or glob patterns (one skeleton)")
    p.add_argument("--asf", help="ASF skeleton of .amc clips")
    p.add_argument("--config", help="job config JSON (core.kinematic.models.KinematicJobConfig; relative clip "
                                    "paths in it are from --job-dir); flags override it")
    p.add_argument("--model", choices=("cvae", "erd", "aclstm"), help="forecaster (default cvae)")
    p.add_argument("--minutes", type=float, help="budget in minutes of training")
    p.add_argument("--iterations", type=int, help="budget in iterations (each steps_per_iteration gradient steps)")
    p.add_argument("--windows", type=int, help="budget in training windows seen")
    p.add_argument("--steps-per-iteration", type=int, help="gradient steps per progress line / checkpoint")
    p.add_argument("--seed", type=int)
    p.add_argument("--threads", type=int, help="torch CPU threads (default 1)")
    p.add_argument("--job-dir", required=True)
    p.add_argument("--resume", action="store_true", help="continue the job in --job-dir from its last checkpoint")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stdout")


def saved_loop_setting(saved_config):
    """data.loop_short_clips for a job resumed with a config that does not say: what the job
    was made with. New jobs learn from short cyclic clips (a 1.3 s run gives no 3 s window
    otherwise; on the CMU locomotion set the held-out MAE / FAE went 0.809 / 1.008 -> 0.678 /
    0.797); a job saved before the setting existed trained without it."""
    if not os.path.exists(saved_config):
        return True
    with open(saved_config) as f:
        try:
            return bool(json.load(f).get("data", {}).get("loop_short_clips", False))
        except json.JSONDecodeError:
            return False  # the resume itself reports the damaged file


def raw_config(args):
    from ..cli import CommandError
    from ..kinematic.dataset import expand_clips

    saved = os.path.join(args.job_dir, "config.json")
    if args.config:
        with open(args.config) as f:
            try:
                raw = json.load(f)
            except json.JSONDecodeError as e:
                raise CommandError(f"{args.config}, line {e.lineno}: not valid JSON ({e.msg})") from None
    elif args.resume and os.path.exists(saved):
        with open(saved) as f:
            raw = json.load(f)
    else:
        raw = {}
    raw, data = dict(raw), dict(raw.get("data") or {})
    if args.clips:
        data["clips"] = list(expand_clips(args.clips))
    if args.asf:
        data["asf"] = os.path.abspath(args.asf)
    if not data.get("clips"):
        raise CommandError("give --clips FILES_OR_GLOBS (or a --config with data.clips, or --resume in a job)")
    if "loop_short_clips" not in data:
        data["loop_short_clips"] = saved_loop_setting(saved) if args.resume else True
    raw["data"] = data
    for key, value in (("model", args.model), ("seed", args.seed), ("num_threads", args.threads),
                       ("steps_per_iteration", args.steps_per_iteration)):
        if value is not None:
            raw[key] = value
    budget = {k: v for k, v in (("minutes", args.minutes), ("iterations", args.iterations),
                                ("samples", args.windows)) if v}
    if budget:
        raw["budget"] = budget
    return raw


def run(args):
    from ..config_util import ConfigError, from_dict, to_dict
    from ..jobs import Budget
    from ..jobs.files import write_json
    from ..kinematic.dataset import job_relative, load_clips
    from ..kinematic.models import KinematicJobConfig
    from ..kinematic.train import train_kinematic

    raw = raw_config(args)
    budget_raw = raw.pop("budget", None)
    if not budget_raw:
        raise ConfigError("set a budget: --minutes, --iterations or --windows")
    budget = from_dict(Budget, budget_raw)
    job = from_dict(KinematicJobConfig, raw)
    # every clip checked before the job dir is touched; relative clip paths in a config are
    # from the job folder, and stay relative in it (a model folder that moves with its clips)
    asf = job_relative([job.data.asf], args.job_dir)[0] if job.data.asf else None
    data = load_clips(job_relative(job.data.clips, args.job_dir), asf, job.data.fps, repair=job.data.repair,
                      align=job.data.align_hinges)
    os.makedirs(args.job_dir, exist_ok=True)
    write_json(os.path.join(args.job_dir, "config.json"), dict(to_dict(job), budget=to_dict(budget)))
    write_json(os.path.join(args.job_dir, "repairs.json"),
               {name: [r.to_dict() for r in fixed] for name, fixed in data.repairs.items()})
    if data.repairs and not args.quiet:
        count = sum(len(fixed) for fixed in data.repairs.values())
        print(f"repaired {count} glitch(es) in {len(data.repairs)} of {len(data.names)} clips (see repairs.json)",
              flush=True)

    def on_iteration(rec):
        if not args.quiet:
            terms = "  ".join(f"{k} {rec[k]:.4g}" for k in ("loss", "recon", "kl", "test_loss") if rec.get(k) is not None)
            print(f"iter {rec['iteration']:5d}  windows {rec['windows']:8d}  {terms}  "
                  f"{rec['windows_per_s']:6.0f} win/s  eta {rec.get('eta_s') or 0:6.0f} s", flush=True)

    result = train_kinematic(job, budget, args.job_dir, resume=args.resume, on_iteration=on_iteration, data=data)
    if not args.quiet:
        print(f"{result.state}: {result.iteration} iterations, {result.windows} windows, {result.elapsed_s:.0f} s")
    return 0
