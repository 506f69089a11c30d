"""The two-stage worker of a Train Motion Synthesizer job (no bpy; runs with the training Python).

    python -m rfc_blender.synth_worker JOB_DIR [--resume] [--threads T]

Stage 1 runs `python -m core train-kinematic` into JOB_DIR/kinematic, stage 2
`python -m core train-dual` on its result into JOB_DIR/control (an RFC job), one after the
other, so the job carries on when Blender is closed between the stages. The driver writes
JOB_DIR/status.json {state, stage, pid, error} (the add-on's jobs.JobInfo reads it as for an
RFC job) and leaves each stage's own status/progress/checkpoints in its folder.

SIGTERM (Cancel) is passed on to the running stage, which checkpoints and exits; the job
is then `cancelled`, and `--resume` continues: a finished stage is skipped, an unfinished
one resumes from its checkpoint. A stage that fails fails the job with its error.
"""
import argparse
import json
import os
import signal
import subprocess
import sys
import time

KINEMATIC, CONTROL = "kinematic", "control"
STAGES = (KINEMATIC, CONTROL)


def read_json(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def write_json(path, obj):
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(obj, f, indent=2, sort_keys=True)
    os.replace(tmp, path)


def stage_budgets(budget, share):
    """(kinematic budget, control budget) from the job's: minutes split by `share`, iterations each."""
    if budget.get("minutes"):
        m = float(budget["minutes"])
        return {"minutes": max(m * share, 0.05)}, {"minutes": max(m * (1.0 - share), 0.05)}
    n = int(budget.get("iterations") or 1)
    return {"iterations": n}, {"iterations": n}


def stage_configs(job_dir, cfg):
    """Write kinematic_config.json and control_config.json (the budgets may change on resume)."""
    kin_budget, ctrl_budget = stage_budgets(cfg.get("budget") or {"minutes": 10.0}, float(cfg.get("kinematic_share", 0.2)))
    kin = json.loads(json.dumps(cfg.get("kinematic") or {}))
    data = dict(kin.get("data") or {})
    data["clips"] = list(cfg["clips"])
    if cfg.get("asf"):
        data["asf"] = cfg["asf"]
    kin.update(data=data, budget=kin_budget, seed=int(cfg.get("seed", 0)))
    kin.setdefault("model", "cvae")
    ctrl = json.loads(json.dumps(cfg.get("control") or {}))
    ctrl.update(kinematic=os.path.join(job_dir, KINEMATIC), budget=ctrl_budget, seed=int(cfg.get("seed", 0)))
    paths = os.path.join(job_dir, "kinematic_config.json"), os.path.join(job_dir, "control_config.json")
    write_json(paths[0], kin)
    write_json(paths[1], ctrl)
    return paths


def stage_state(stage_dir):
    return (read_json(os.path.join(stage_dir, "status.json")) or {}).get("state")


def stage_command(job_dir, stage, config_path, threads):
    stage_dir = os.path.join(job_dir, stage)
    resume = os.path.exists(os.path.join(stage_dir, "checkpoint.pt"))
    if stage == KINEMATIC:
        cmd = ["-m", "core", "train-kinematic", "--config", config_path, "--job-dir", stage_dir,
               "--threads", str(threads)]
    else:
        cmd = ["-m", "core", "train-dual", config_path, "--job-dir", stage_dir, "--threads", str(threads)]
    return [sys.executable] + cmd + (["--resume"] if resume else [])


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m rfc_blender.synth_worker")
    p.add_argument("job_dir")
    p.add_argument("--resume", action="store_true")
    p.add_argument("--threads", type=int, default=1)
    args = p.parse_args(argv)
    job_dir = os.path.abspath(args.job_dir)
    cfg = read_json(os.path.join(job_dir, "job.json"))
    status_path = os.path.join(job_dir, "status.json")
    state = {"child": None, "stop": False}

    def status(st, stage, **extra):
        write_json(status_path, {"state": st, "stage": stage, "pid": os.getpid(), "time": time.time(), **extra})

    def on_signal(signum, _frame):
        state["stop"] = True
        child = state["child"]
        if child is not None and child.poll() is None:
            child.send_signal(signal.SIGTERM)

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    if cfg is None:
        print(f"error: {job_dir} has no readable job.json", flush=True)
        return 2
    stage = KINEMATIC
    try:
        paths = dict(zip(STAGES, stage_configs(job_dir, cfg)))
        for stage in STAGES:
            stage_dir = os.path.join(job_dir, stage)
            done_file = "model.pt" if stage == KINEMATIC else "policy.pt"
            if stage_state(stage_dir) == "done" and os.path.exists(os.path.join(stage_dir, done_file)):
                continue
            if state["stop"]:
                status("cancelled", stage)
                return 0
            status("running", stage)
            cmd = stage_command(job_dir, stage, paths[stage], max(1, args.threads))
            print(f"$ {' '.join(cmd)}", flush=True)
            state["child"] = subprocess.Popen(cmd, stdin=subprocess.DEVNULL)
            if state["stop"]:  # cancelled while the stage was being started
                state["child"].send_signal(signal.SIGTERM)
            code = state["child"].wait()
            state["child"] = None
            child_status = read_json(os.path.join(stage_dir, "status.json")) or {}
            if child_status.get("state") == "cancelled" or (state["stop"] and code == 0):
                status("cancelled", stage)
                return 0
            if code != 0 or child_status.get("state") != "done":
                error = child_status.get("error") or f"the {stage} stage exited with status {code} (see worker.log)"
                status("failed", stage, error=f"{stage} stage: {error}")
                return 1
        status("done", CONTROL)
        return 0
    except Exception as e:  # a driver bug must still end the job with a message
        status("failed", stage, error=f"{type(e).__name__}: {e}")
        raise


if __name__ == "__main__":
    sys.exit(main())
