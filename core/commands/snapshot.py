"""`python -m core snapshot JOB_DIR OUT_DIR`: what a job folder needs to be used and resumed
elsewhere (a trained model committed into the repository, models/), and nothing else.

Copies the config, the last checkpoint (resume), the progress (the curve; lines newer than the
checkpoint are dropped by a resume), the status and the trained model: model.pt of a
kinematic job; policy.pt of a PPO job, written from the checkpoint when the job is still
running (a running job writes policy.pt only when it ends), so a snapshot of a live job is
usable at once. Logs and synthesis results stay behind. Works on a running job: every file
it reads is written atomically, and the checkpoint is copied before the progress.
"""
import os
import shutil

KEEP = ("config.json", "repairs.json", "checkpoint.pt", "checkpoint.json", "progress.jsonl", "evals.jsonl",
        "best.pt", "best.json", "model.pt", "model.json", "policy.pt", "policy.json")
"""The files kept, in copy order (the checkpoint before the progress that must cover it)."""


def add_parser(subparsers):
    p = subparsers.add_parser("snapshot", help="copy what a job needs to synthesize and resume (for models/)",
                              description="Copy a train / train-dual / train-kinematic job folder's config, "
                                          "checkpoint, progress and trained model into OUT_DIR (no logs); a "
                                          "running PPO job gets policy.pt from its last checkpoint.")
    p.add_argument("job_dir", metavar="JOB_DIR")
    p.add_argument("out_dir", metavar="OUT_DIR")
    p.add_argument("--no-checkpoint", action="store_true",
                   help="leave the checkpoint out (a finished job that will not be resumed)")


def policy_from_checkpoint(job_dir, out_dir):
    """Write out_dir/policy.pt (+ .json) from job_dir's checkpoint.pt: the mean-action policy
    of the checkpoint's iteration, as the job would write it on ending there. -> its meta."""
    from ..jobs import load_checkpoint, save_policy
    from ..jobs.files import read_json
    from ..ppo.config import PPOConfig
    from ..ppo.trainer import PPO
    from ..config_util import from_dict

    meta, state, _ = load_checkpoint(job_dir)
    ppo_cfg = read_json(os.path.join(job_dir, "config.json"))["ppo"]
    ppo = PPO(meta["obs_dim"], meta["act_dim"], from_dict(PPOConfig, ppo_cfg))
    ppo.load_weights(state)  # networks, log std and observation normalizer
    return save_policy(out_dir, ppo, {"iteration": meta["iteration"], "samples": meta["samples"],
                                      "config_hash": meta["config_hash"]})


def snapshot(job_dir, out_dir, checkpoint=True):
    """Copy job_dir's KEEP files into out_dir (made if missing); -> the names written."""
    from ..jobs.files import read_json, write_json

    os.makedirs(out_dir, exist_ok=True)
    written = []
    for name in KEEP:
        src = os.path.join(job_dir, name)
        if not os.path.exists(src) or (not checkpoint and name.startswith("checkpoint")):
            continue
        if name.startswith("policy") and _policy_is_stale(job_dir):
            continue  # a running job's policy.pt is older than its checkpoint: written from it below
        shutil.copyfile(src, os.path.join(out_dir, name))
        written.append(name)
    if "checkpoint.pt" in written and "obs_dim" in (read_json(os.path.join(out_dir, "checkpoint.json"), {}) or {}):
        # A PPO job: its checkpoint.json and policy.pt from the copied checkpoint.pt (the live
        # job may have written a newer one while this copied).
        from ..jobs import load_checkpoint
        from ..jobs.checkpoint import FORMAT

        meta = load_checkpoint(out_dir)[0]
        write_json(os.path.join(out_dir, "checkpoint.json"), dict(meta, format=FORMAT))
        if _policy_is_stale(out_dir):
            policy_from_checkpoint(out_dir, out_dir)
            written += ["policy.pt", "policy.json"]
    status = read_json(os.path.join(job_dir, "status.json"), {}) or {}
    # a snapshot is never running: its process is on another machine, or gone
    write_json(os.path.join(out_dir, "status.json"),
               {k: v for k, v in dict(status, state="done" if status.get("state") == "done" else "cancelled").items()
                if k != "pid"})
    return written + ["status.json"]


def _policy_is_stale(job_dir):
    """True when job_dir's policy.pt is missing or older than its checkpoint (a live PPO job)."""
    from ..jobs.files import read_json

    ckpt = read_json(os.path.join(job_dir, "checkpoint.json"), None)
    if ckpt is None or "obs_dim" not in ckpt:
        return False  # no PPO checkpoint (a kinematic job keeps its model.pt)
    pol = read_json(os.path.join(job_dir, "policy.json"), None)
    return pol is None or pol.get("iteration") != ckpt.get("iteration")


def run(args):
    from ..cli import CommandError

    if not os.path.exists(os.path.join(args.job_dir, "config.json")):
        raise CommandError(f"{args.job_dir}: not a job folder (no config.json)")
    written = snapshot(args.job_dir, args.out_dir, checkpoint=not args.no_checkpoint)
    print(f"{args.out_dir}: {', '.join(written)}")
    return 0
