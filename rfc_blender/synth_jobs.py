"""Motion-synthesizer jobs and synthesis runs seen from the add-on: no bpy here.

A Train Motion Synthesizer job is one folder in the jobs folder, shown as one job:
    job.json        {"kind": "synth", clips, asf, budget, kinematic_share, kinematic, control, seed}
    blender.json    armature (the rig the actions came from, if any), python, scene fps
    clips/          the exported actions (.npz, core.mocap.clipfile), when trained on actions
    kinematic/      stage 1: `core train-kinematic` (the CVAE kinematic policy)
    control/        stage 2: `core train-dual` on it (the RFC control policy; its policy.pt)
    status.json     the driver's {state, stage, pid, error} (rfc_blender/synth_worker.py)
    worker.log      the driver's and both stages' output
    synth/          result .npz of each synthesis (seed, seconds), baked by Bake Synthesis/Crowd

Bake Synthesis runs `python -m core synthesize DIR --seconds S --seed N --out F --json`; a
crowd's `SynthPool` runs at most `workers` processes of rfc_blender/synth_many.py (the same
synthesis, several seeds per process).
"""
import json
import os
import subprocess
import time

from . import jobs
from .synth_worker import CONTROL, KINEMATIC

KINEMATIC_SHARE = 0.2
"""The part of a minutes budget the kinematic CVAE gets: it learns much faster per minute
than the control policy, which needs most of the simulation time."""


def job_config(clips, asf="", minutes=10.0, iterations=None, seed=0, mode="implicit", overrides=None,
               share=KINEMATIC_SHARE):
    """job.json of a synthesizer job. overrides: {"kinematic": {...}, "control": {...}} merged one level deep."""
    budget = {"iterations": int(iterations)} if iterations else {"minutes": float(minutes)}
    cfg = {"kind": "synth", "clips": [os.path.abspath(c) for c in clips], "asf": os.path.abspath(asf) if asf else "",
           "budget": budget, "kinematic_share": float(share), "seed": int(seed),
           "kinematic": {"model": "cvae"}, "control": {"env": {"residual_mode": mode}}}
    for stage, extra in (overrides or {}).items():
        for key, value in extra.items():
            if isinstance(value, dict) and isinstance(cfg[stage].get(key), dict):
                cfg[stage][key] = {**cfg[stage][key], **value}
            else:
                cfg[stage][key] = value
    return cfg


def worker_command(job_dir, resume=False, threads=1):
    return ["-m", "rfc_blender.synth_worker", os.path.abspath(job_dir), "--threads", str(max(1, int(threads)))] + (
        ["--resume"] if resume else [])


def launch(job_dir, python, resume=False, threads=1):
    """Start the two-stage driver (own session, output in worker.log); returns its Popen."""
    return jobs.launch(job_dir, python, resume=resume, threads=threads,
                       command=worker_command(job_dir, resume=resume, threads=threads))


def control_dir(job_dir):
    """The folder holding the control policy (policy.pt): a synthesizer job's control/, or a train-dual job itself."""
    job_dir = os.path.abspath(job_dir)
    inner = os.path.join(job_dir, CONTROL)
    if os.path.exists(os.path.join(inner, "policy.pt")) or os.path.isdir(inner):
        return inner
    return job_dir


class SynthJobInfo(jobs.JobInfo):
    """A Train Motion Synthesizer job as one entry of the jobs list: state from the driver,
    progress and curve from the stage that runs (kinematic: loss; control: imitation return)."""

    kind = "synth"
    evaluates = False

    def __init__(self, job_dir):
        self.stage_records = {KINEMATIC: [], CONTROL: []}
        super().__init__(job_dir)

    @property
    def budget(self):
        return self.config.get("budget") or {}

    @property
    def share(self):
        return float(self.config.get("kinematic_share", KINEMATIC_SHARE))

    def refresh(self):
        status = jobs._read_json(os.path.join(self.job_dir, "status.json")) or {}
        self._stage = status.get("stage")
        return super().refresh()

    @property
    def stage(self):
        """The stage that runs (or ran last): 'kinematic' or 'control' (from the driver's status)."""
        if getattr(self, "_stage", None) in (KINEMATIC, CONTROL):
            return self._stage
        return CONTROL if self.stage_records[CONTROL] else KINEMATIC

    def stage_label(self):
        return "stage 1/2 kinematic policy" if self.stage == KINEMATIC else "stage 2/2 control policy"

    def _read_progress(self):
        paths = {s: os.path.join(self.job_dir, s, "progress.jsonl") for s in (KINEMATIC, CONTROL)}
        key = tuple(jobs.file_key(p) for p in paths.values())
        if key == self._progress_key:
            return
        self._progress_key = key
        for s, p in paths.items():
            self.stage_records[s] = [dict(r, stage=s) for r in jobs.read_jsonl(p)]
        self.records = self.stage_records[KINEMATIC] + self.stage_records[CONTROL]
        self.curve_version += 1

    def _stage_fraction(self, stage, budget):
        recs = self.stage_records[stage]
        if not recs:
            return 0.0
        rec = recs[-1]
        if budget.get("minutes"):
            return min(1.0, (rec.get("wall_s") or 0.0) / (60.0 * budget["minutes"]))
        return min(1.0, (rec.get("iteration") or 0) / max(1, budget.get("iterations") or 1))

    @property
    def fraction(self):
        from .synth_worker import stage_budgets

        if self.state == jobs.DONE:
            return 1.0
        kb, cb = stage_budgets(self.budget or {"minutes": 10.0}, self.share)
        if self.stage_records[CONTROL] or self.stage == CONTROL:
            return float(self.share + (1.0 - self.share) * self._stage_fraction(CONTROL, cb))
        return float(self.share * self._stage_fraction(KINEMATIC, kb))

    @property
    def eta_s(self):
        if self.state in jobs.FINAL:
            return None
        from .synth_worker import stage_budgets

        eta = self.last.get("eta_s")
        if self.stage == KINEMATIC:
            _, cb = stage_budgets(self.budget or {"minutes": 10.0}, self.share)
            if eta is not None and cb.get("minutes"):
                eta += 60.0 * cb["minutes"]
        return eta

    @property
    def has_policy(self):
        return os.path.exists(os.path.join(self.job_dir, CONTROL, "policy.pt"))

    @property
    def can_resume(self):
        return self.state in (jobs.CANCELLED, jobs.FAILED) and os.path.exists(
            os.path.join(self.job_dir, KINEMATIC, "checkpoint.pt"))

    def relaunch(self, python, threads=1):
        return launch(self.job_dir, python, resume=True, threads=threads)

    def curve_points(self):
        """The running stage's curve: the CVAE's loss (ELBO) against windows, then the
        control policy's imitation return against samples."""
        if self.stage == KINEMATIC:
            return [(r.get("windows") or 0, r.get("loss")) for r in self.stage_records[KINEMATIC]
                    if r.get("loss") is not None]
        return [(r.get("samples") or 0, r.get("imitation_return")) for r in self.stage_records[CONTROL]
                if r.get("imitation_return") is not None]

    def curve_args(self):
        """plot.curve_image's arguments: the running stage's curve against its own count (no evaluations)."""
        if self.stage == KINEMATIC:
            return {"points": self.curve_points(), "x_label": "TRAINING WINDOWS", "y_label": "CVAE LOSS"}
        return {"points": self.curve_points(), "x_label": "SAMPLES", "y_label": "RETURN"}

    def summary_line(self):
        rec = self.last
        bits = [self.state]
        if self.state not in (jobs.DONE,):
            bits.append(self.stage_label())
        if rec:
            if rec.get("stage") == KINEMATIC:
                bits.append(f"it {rec.get('iteration')}, loss {rec.get('loss', 0):.3g}")
            else:
                bits.append(f"it {rec.get('iteration')}, {rec.get('samples') or 0:,} samples")
                if rec.get("imitation_return") is not None:
                    bits.append(f"return {rec['imitation_return']:.2f}")
        eta = self.eta_s
        if eta is not None and self.state == jobs.RUNNING:
            bits.append(f"ETA {jobs.format_seconds(eta)}")
        return ", ".join(bits)


def progress_line(info, rec):
    """One line per iteration of either stage for batch output."""
    if rec.get("stage") == KINEMATIC:
        what = f"kinematic iteration {rec.get('iteration')}  windows {rec.get('windows')}  loss {rec.get('loss', 0):.4g}"
    else:
        ret = rec.get("imitation_return")
        what = (f"control iteration {rec.get('iteration')}  samples {rec.get('samples')}  "
                f"return {'-' if ret is None else f'{ret:.3f}'}")
    eta = info.eta_s
    return (f"[rfc] {info.name}: {what}  {100 * info.fraction:3.0f}%  "
            f"ETA {jobs.format_seconds(eta) if eta is not None else '-'}")


# ---------------------------------------------------------------------------- synthesis runs

def result_path(job_dir, seed, seconds, tag="", out_dir=None):
    """Where the synthesis of (seed, seconds) goes: JOB/synth/[tag_]seed<N>_<S>s.npz, or in
    out_dir (a bundled synthesizer's folder is only read: bundled.results_dir)."""
    folder = out_dir or os.path.join(os.path.abspath(job_dir), "synth")
    os.makedirs(folder, exist_ok=True)
    return os.path.join(folder, f"{tag + '_' if tag else ''}seed{int(seed)}_{float(seconds):g}s.npz")


def synthesize_command(python, job_dir, seconds, seed, out):
    return [python, "-m", "core", "synthesize", control_dir(job_dir), "--seconds", repr(float(seconds)),
            "--seed", str(int(seed)), "--out", out, "--json"]


def _figures(stdout):
    for line in reversed((stdout or "").strip().splitlines()):
        try:
            return json.loads(line)
        except ValueError:
            continue
    return {}


def check_trained(job_dir):
    if not os.path.exists(os.path.join(control_dir(job_dir), "policy.pt")):
        raise RuntimeError(f"{os.path.basename(os.path.normpath(job_dir))} has no trained control policy yet "
                           "(train the motion synthesizer first)")


def synthesize(python, job_dir, seconds, seed, out=None, timeout=3600, out_dir=None):
    """Run one synthesis (blocking); returns (result path, figures dict). Raises RuntimeError."""
    check_trained(job_dir)
    out = out or result_path(job_dir, seed, seconds, out_dir=out_dir)
    try:
        proc = subprocess.run(synthesize_command(python, job_dir, seconds, seed, out), cwd=jobs.ENGINE_ROOT,
                              env=jobs._worker_env(1), capture_output=True, text=True, timeout=timeout)
    except (OSError, subprocess.TimeoutExpired) as e:
        raise RuntimeError(f"synthesis failed: {e}") from None
    if proc.returncode != 0 or not os.path.exists(out):
        raise RuntimeError(f"synthesis failed: {jobs._last_error(proc.stderr or proc.stdout)}")
    return out, _figures(proc.stdout)


class SynthPool:
    """Synthesis of many (seed, seconds) tasks by at most `workers` processes at once.

    The tasks are dealt round-robin to min(workers, tasks) processes of
    `python -m rfc_blender.synth_many` (several seeds per process: the interpreter, torch and
    mujoco start once), which report each finished seed by a line in their log. With
    `ray_address`, one such process runs every task as a Ray task on that cluster (the
    characters spread over its nodes; the results still land in this job's synth/ folder).
    `poll()` starts the workers, reads their logs and returns the tasks that finished since
    the last call (dicts: index, seed, seconds, out, figures, error, wall_s); nothing blocks.
    """

    TAG, ERROR_TAG = "RFC_SYNTH ", "RFC_SYNTH_ERROR "

    def __init__(self, python, job_dir, tasks, workers=1, tag="", ray_address=None, out_dir=None):
        check_trained(job_dir)
        self.python, self.job_dir, self.tag = python, os.path.abspath(job_dir), tag or "synth"
        self.ray_address = ray_address or None
        self.tasks = [dict(index=i, seed=int(seed), seconds=float(sec), out=result_path(job_dir, seed, sec, tag, out_dir),
                           figures=None, error=None) for i, (seed, sec) in enumerate(tasks)]
        n = 1 if self.ray_address else max(1, min(int(workers), len(self.tasks)))
        self.workers = [{"tasks": self.tasks[w::n], "proc": None, "log": None, "offset": 0, "done": 0, "since": None}
                        for w in range(n)] if self.tasks else []
        self.finished = []
        self.reported = set()  # indices of the tasks in `finished`
        self.started = False

    def _start(self, w, worker):
        folder = os.path.dirname(worker["tasks"][0]["out"])
        worker["log"] = os.path.join(folder, f"{self.tag}_worker{w}.log")
        seconds = worker["tasks"][0]["seconds"]
        cmd = [self.python, "-m", "rfc_blender.synth_many", control_dir(self.job_dir), "--seconds", repr(seconds),
               "--seeds", *[str(t["seed"]) for t in worker["tasks"]], "--outs", *[t["out"] for t in worker["tasks"]]]
        if self.ray_address:
            cmd += ["--ray-address", self.ray_address]
        with open(worker["log"], "w") as log:
            log.write(f"$ {' '.join(cmd)}\n")
            log.flush()
            worker["offset"] = log.tell()
            worker["proc"] = subprocess.Popen(cmd, cwd=jobs.ENGINE_ROOT, env=jobs._worker_env(1), stdout=log,
                                              stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        worker["since"] = time.perf_counter()

    def _read(self, worker):
        """New complete lines of a worker's log."""
        try:
            with open(worker["log"], "rb") as f:
                f.seek(worker["offset"])
                data = f.read()
        except OSError:
            return []
        end = data.rfind(b"\n") + 1
        worker["offset"] += end
        return data[:end].decode("utf-8", "replace").splitlines()

    def _report(self, worker, line, done):
        for tag, key in ((self.TAG, "figures"), (self.ERROR_TAG, "error")):
            if line.startswith(tag):
                info = json.loads(line[len(tag):])
                # By seed, not by order: Ray reports the seeds as they finish.
                task = next(t for t in worker["tasks"] if t["seed"] == info.get("seed") and t["index"] not in self.reported)
                worker["done"] += 1
                now = time.perf_counter()
                task["wall_s"], worker["since"] = now - worker["since"], now
                task[key] = info if key == "figures" else info.get("error", "failed")
                self.finished.append(task)
                self.reported.add(task["index"])
                done.append(task)

    def poll(self):
        if not self.started:
            self.started = True
            for w, worker in enumerate(self.workers):
                self._start(w, worker)
        done = []
        for worker in self.workers:
            proc = worker["proc"]
            if proc is None or worker["done"] == len(worker["tasks"]):
                continue
            ended = proc.poll() is not None
            for line in self._read(worker):
                self._report(worker, line, done)
            if ended and worker["done"] < len(worker["tasks"]):
                why = jobs._last_error(open(worker["log"], errors="replace").read()) if os.path.exists(
                    worker["log"]) else "no output"
                if proc.returncode < 0:  # killed (SIGKILL, the OOM killer): no output says so
                    why = f"killed by signal {-proc.returncode} (pid {proc.pid})"
                for task in [t for t in worker["tasks"] if t["index"] not in self.reported]:
                    task["error"], task["wall_s"] = f"the synthesis worker stopped: {why}", 0.0
                    self.finished.append(task)
                    self.reported.add(task["index"])
                    done.append(task)
                worker["done"] = len(worker["tasks"])
        return done

    @property
    def running(self):
        """(start time of the task in flight) of each worker still busy."""
        return [w["since"] for w in self.workers if w["proc"] is not None and w["done"] < len(w["tasks"])]

    @property
    def complete(self):
        return len(self.finished) == len(self.tasks)

    def cancel(self):
        for worker in self.workers:
            proc = worker["proc"]
            if proc is not None and proc.poll() is None:
                proc.kill()
                proc.wait()
            worker["done"] = len(worker["tasks"])

    def wait(self, on_done=None, poll_s=0.1):
        """Block until every task ended; on_done(task) for each as it finishes. Returns the tasks."""
        while True:
            for task in self.poll():
                if on_done:
                    on_done(task)
            if self.complete:
                return self.tasks
            time.sleep(poll_s)
