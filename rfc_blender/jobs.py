"""Training jobs seen from the add-on: write, launch, poll, cancel, resume, wait. No bpy here.

A job is a folder (the only thing Blender and the worker share, see core/jobs):
    job.json        the config the add-on wrote (the worker resolves it into config.json)
    motion.npz      the exported clip (core.mocap.clipfile)
    blender.json    what Blender needs to bake it back: armature, action, frames, scene fps
    worker.log      the worker's stdout + stderr (the message when it dies before status.json)
    worker.pid      the pid the add-on launched (status.json has it only once the worker runs)
    status.json, progress.jsonl, checkpoint.pt, policy.pt, result.npz   (written by core)
    evals.jsonl, best.pt, best.json   (core: the periodic evaluations and the best policy so far)

The worker is `python -m core train job.json --job-dir DIR` run by the configured
interpreter, with no shell, cwd and PYTHONPATH at the folder that holds `core/` (the
extension's root), in its own session so it survives Blender closing; a reopened Blender
finds it again from disk (`scan`) and follows it by its pid.
"""
import datetime
import json
import os
import re
import signal
import subprocess
import sys
import time

from . import plot, png, quality
from .env_install import pins_for, venv_python

ENGINE_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
"""The folder holding `core/` and `rfc_blender/`: the extension's root (or the source tree)."""

JOB_CONFIG, META, LOG, PIDFILE = "job.json", "blender.json", "worker.log", "worker.pid"
CURVE_PNG = "learning_curve.png"
EVALS, BEST_POLICY = "evals.jsonl", "best.pt"
POLICY_FILES = (BEST_POLICY, "policy.pt")
"""What `core evaluate` plays by default (and so Bake), first found first: the best evaluated
policy (written from a job's first iteration on), else the final one (a job trained before
jobs evaluated themselves)."""
STARTING, RUNNING, DONE, CANCELLED, FAILED = "starting", "running", "done", "cancelled", "failed"
FINAL = (DONE, CANCELLED, FAILED)

_children = {}
"""job_dir -> Popen of workers launched by this process (polled so they never linger as zombies)."""


# ---------------------------------------------------------------------------- the interpreter

CHECK_SCRIPT = r"""
import json, sys
out = {"python": sys.executable, "version": sys.version.split()[0], "modules": {}}
for name in ("numpy", "mujoco", "torch"):
    try:
        mod = __import__(name)
        out["modules"][name] = getattr(mod, "__version__", "?")
    except Exception as e:
        out["modules"][name] = None
        out.setdefault("errors", {})[name] = f"{type(e).__name__}: {e}"
print("RFC_ENV " + json.dumps(out))
"""
REQUIRED = ("numpy", "mujoco", "torch")
MIN_PYTHON = (3, 10)
"""The engine's dataclasses use `X | None` annotations, evaluated at import from 3.10 on."""
PINS = pins_for((3, 11))
"""The versions of the project's own 3.11 venv (requirements.txt); a 3.13 one has numpy 2.3.5."""

_check_cache = {}


def check_interpreter(python, timeout=120.0, use_cache=True):
    """What `python` can import: {ok, python, version, modules {name: version|None}, missing, message}.

    Runs the interpreter in a subprocess (no shell); never raises.
    """
    python = os.path.expanduser(str(python or ""))
    if use_cache and python in _check_cache:
        return _check_cache[python]
    out = {"ok": False, "python": python, "version": None, "modules": {}, "missing": list(REQUIRED)}
    if not python:
        out["message"] = "no Python interpreter is set"
        return out
    if not os.path.isfile(python) or not os.access(python, os.X_OK):
        out["message"] = f"{python} is not an executable file"
        return out
    try:
        proc = subprocess.run([python, "-c", CHECK_SCRIPT], capture_output=True, text=True, timeout=timeout,
                              cwd=ENGINE_ROOT, env=_worker_env(1))
    except (OSError, subprocess.TimeoutExpired) as e:
        out["message"] = f"{python} could not be run ({e})"
        return out
    line = next((s for s in proc.stdout.splitlines() if s.startswith("RFC_ENV ")), None)
    if line is None:
        out["message"] = f"{python} did not answer: {(proc.stderr or proc.stdout).strip()[-300:]}"
        return out
    info = json.loads(line[len("RFC_ENV "):])
    out.update(version=info["version"], modules=info["modules"], errors=info.get("errors", {}))
    out["missing"] = [m for m in REQUIRED if not info["modules"].get(m)]
    version = tuple(int(x) for x in re.findall(r"\d+", info["version"])[:2])
    out["ok"] = not out["missing"] and version >= MIN_PYTHON
    if version < MIN_PYTHON:
        out["message"] = (f"{python} is Python {info['version']}; training needs Python "
                          f"{'.'.join(map(str, MIN_PYTHON))} or newer (3.11 is tested): set another one in the "
                          "preferences, or press 'Install training environment'")
    elif out["ok"]:
        out["message"] = f"{python}: Python {info['version']}, " + ", ".join(
            f"{m} {info['modules'][m]}" for m in REQUIRED)
    else:
        out["message"] = (f"{python} (Python {info['version']}) lacks {', '.join(out['missing'])}: press "
                          "'Install training environment', or set the path of a Python that has "
                          + " ".join(f"{m}=={v}" for m, v in PINS.items()))
    _check_cache[python] = out
    return out


def project_venv_python(root=ENGINE_ROOT):
    """The source tree's `.venv/bin/python` (or Scripts\\python.exe), or None."""
    for rel in (os.path.join(".venv", "bin", "python"), os.path.join(".venv", "Scripts", "python.exe")):
        path = os.path.join(root, rel)
        if os.path.isfile(path):
            return path
    return None


def usable_interpreter(user_path="", installed_venv=None):
    """The interpreter a new job's worker runs with, checked before anything is made;
    RuntimeError with one line saying what is wrong (missing, too old, lacking a package)."""
    python, how = detect_interpreter(user_path, installed_venv=installed_venv)
    if python is None:
        raise RuntimeError(how)
    info = check_interpreter(python)
    if not info["ok"]:
        raise RuntimeError(f"the training Python ({how}): {info['message']}")
    return python


def detect_interpreter(user_path="", installed_venv=None, blender_python=None):
    """(python, how) the worker should use, or (None, why not).

    Order: a path the user set; Blender's own Python if it imports mujoco and torch; the
    training environment installed by the add-on; the source tree's .venv.
    """
    if user_path:
        return os.path.expanduser(user_path), "set in the preferences"
    candidates = [(blender_python or sys.executable, "Blender's own Python")]
    if installed_venv:
        candidates.append((venv_python(installed_venv), "the installed training environment"))
    candidates.append((project_venv_python(), "the project's .venv"))
    for python, how in candidates:
        if python and check_interpreter(python)["ok"]:
            return python, how
    return None, ("no interpreter with mujoco and torch found (Blender's own Python lacks them): "
                  "press 'Install training environment' or set the Python path in the preferences")


# ---------------------------------------------------------------------------- writing and launching

def slug(name):
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_.") or "job"


def new_job_dir(jobs_root, name):
    """A fresh folder jobs_root/<name>-<YYYYmmdd-HHMMSS>[-k]."""
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    base = os.path.join(os.path.abspath(jobs_root), f"{slug(name)}-{stamp}")
    path, k = base, 1
    while os.path.exists(path):
        path, k = f"{base}-{k}", k + 1
    os.makedirs(path)
    return path


def job_config(clip_file, mode="implicit", explicit_bodies=(), preset="fast", minutes=10.0, iterations=None,
               seed=0, overrides=None, motion="auto"):
    """The job config dict (core/training.py keys) for a clip file and the panel's settings;
    `motion` is the kind of motion: "auto" (the engine's default, left out of the config: a
    clip that runs gets "run", core.motion_kind) or one of core.training.MOTION_SETTINGS
    ("general", "run"), spelled out.

    `overrides` (a dict of the same keys) is merged on top, one level deep (tests use it for
    tiny networks and batches).
    """
    env = {"residual_mode": mode}
    if mode == "explicit" and explicit_bodies:
        env["explicit_bodies"] = list(explicit_bodies)
    budget = {"iterations": int(iterations)} if iterations else {"minutes": float(minutes)}
    cfg = {"clip": clip_file, "env": env, "ppo_preset": preset, "budget": budget, "seed": int(seed)}
    if motion != "auto":
        if motion != "general" and mode != "implicit":
            raise ValueError(f"motion kind {motion!r} caps the implicit residual force: it needs RFC-Implicit, "
                             f"not {mode!r}")
        cfg["motion"] = motion
    return merged_settings(cfg, overrides)


def merged_settings(base, overrides):
    """Job config dict `base` with `overrides` (the same keys) on top, one level deep: a
    section given in both keeps base's settings that overrides does not name."""
    cfg = dict(base)
    for key, value in (overrides or {}).items():
        if isinstance(value, dict) and isinstance(cfg.get(key), dict):
            cfg[key] = {**cfg[key], **value}
        else:
            cfg[key] = value
    return cfg


def write_job(job_dir, config, meta):
    """Write job.json and blender.json; returns the config path."""
    path = os.path.join(job_dir, JOB_CONFIG)
    _write_json(path, config)
    _write_json(os.path.join(job_dir, META), meta)
    return path


def _write_json(path, obj):
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(obj, f, indent=2, sort_keys=True)
    os.replace(tmp, path)


def _read_json(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def _worker_env(threads):
    env = dict(os.environ)
    env["PYTHONPATH"] = ENGINE_ROOT + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        env[var] = str(max(1, int(threads)))
    env.pop("PYTHONHOME", None)  # Blender sets it for its own Python; the worker may be another one
    env["PYTHONNOUSERSITE"] = "1"
    env["PYTHONUNBUFFERED"] = "1"
    return env


def launch(job_dir, python, resume=False, threads=1, extra_args=(), command=None):
    """Start the worker (or `--resume` it) and return its Popen at once.

    No shell; stdout+stderr appended to worker.log; its own session, so it outlives Blender.
    command: the worker's arguments after the interpreter (default `-m core train ...`; the
    motion synthesizer's two-stage driver passes its own, see synth_jobs).
    """
    job_dir = os.path.abspath(job_dir)
    if command is not None:
        cmd = [python] + list(command)
    else:
        cmd = [python, "-m", "core", "train"]
        if not resume:
            cmd.append(os.path.join(job_dir, JOB_CONFIG))
        cmd += ["--job-dir", job_dir, "--threads", str(max(1, int(threads)))]
        if resume:
            cmd.append("--resume")
    cmd += list(extra_args)
    log = open(os.path.join(job_dir, LOG), "a")
    log.write(f"$ {' '.join(cmd)}\n")
    log.flush()
    kwargs = {"start_new_session": True} if os.name != "nt" else {
        "creationflags": getattr(subprocess, "CREATE_NEW_PROCESS_GROUP", 0)}
    try:
        proc = subprocess.Popen(cmd, cwd=ENGINE_ROOT, env=_worker_env(threads), stdout=log, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, **kwargs)
    finally:
        log.close()
    with open(os.path.join(job_dir, PIDFILE), "w") as f:
        f.write(f"{proc.pid}\n")
    _children[job_dir] = proc
    return proc


_evaluating = {}
"""job_dir -> Popen of `core evaluate` runs started in the background (see start_evaluate)."""


def start_evaluate(job_dir, python):
    """Start `python -m core evaluate DIR` in the background (output in evaluate.log); returns the Popen.

    The poller does this when a job ends, so result.npz is ready by the time Bake is pressed.
    """
    job_dir = os.path.abspath(job_dir)
    proc = _evaluating.get(job_dir)
    if proc is not None and proc.poll() is None:
        return proc
    with open(os.path.join(job_dir, "evaluate.log"), "w") as log:
        proc = subprocess.Popen([python, "-m", "core", "evaluate", job_dir, "--json"], cwd=ENGINE_ROOT,
                                env=_worker_env(1), stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    _evaluating[job_dir] = proc
    return proc


def evaluating(job_dir):
    """True while a background evaluation of the job runs."""
    proc = _evaluating.get(os.path.abspath(job_dir))
    return proc is not None and proc.poll() is None


def evaluate(job_dir, python, timeout=600):
    """Run `python -m core evaluate DIR --json` (blocking); returns the metrics dict. Raises RuntimeError.

    A background evaluation of the same job is waited for instead of starting a second one.
    """
    proc = _evaluating.pop(os.path.abspath(job_dir), None)
    if proc is not None:
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
        if proc.returncode == 0 and not result_is_stale(job_dir):
            return _read_json(os.path.join(job_dir, "metrics.json"))
    cmd = [python, "-m", "core", "evaluate", os.path.abspath(job_dir), "--json"]
    try:
        proc = subprocess.run(cmd, cwd=ENGINE_ROOT, env=_worker_env(1), capture_output=True, text=True, timeout=timeout)
    except (OSError, subprocess.TimeoutExpired) as e:
        raise RuntimeError(f"evaluating {job_dir} failed: {e}") from None
    if proc.returncode != 0:
        raise RuntimeError(f"evaluating {job_dir} failed: {_last_error(proc.stderr or proc.stdout)}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def policy_file(job_dir):
    """The policy file `core evaluate` would play (see POLICY_FILES), or None."""
    return next((p for p in (os.path.join(job_dir, f) for f in POLICY_FILES) if os.path.exists(p)), None)


def result_is_stale(job_dir):
    """True when result.npz is missing or older than the policy evaluate would play now.

    While a job runs, a new best.pt makes the result stale; the final policy.pt written
    after best.pt does not, since evaluate keeps playing the best one.
    """
    result, policy = os.path.join(job_dir, "result.npz"), policy_file(job_dir)
    if not os.path.exists(result):
        return True
    return policy is not None and os.path.getmtime(policy) > os.path.getmtime(result)


# ---------------------------------------------------------------------------- polling

def pid_alive(pid, job_dir=None):
    """Whether the worker process exists (a finished child of ours is reaped first)."""
    if not pid:
        return False
    proc = _children.get(os.path.abspath(job_dir)) if job_dir else None
    if proc is not None and proc.pid == int(pid):
        return proc.poll() is None
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True
    return True


def _last_error(text, lines=3):
    """The telling line(s) at the end of a worker's output (the exception, not the traceback)."""
    text = [s for s in (text or "").strip().splitlines() if s.strip() and not s.startswith("$ ")]
    if not text:
        return "no output"
    for s in reversed(text):
        m = re.search(r"No module named '([^']+)'", s)
        if m:
            return (f"the training Python lacks the module '{m.group(1)}': check the training environment in the "
                    "add-on's preferences")
    for s in reversed(text):
        if re.match(r"^(\w+\.)*\w*(Error|Exception)\b", s) or s.startswith("error:") or "Error:" in s:
            return s.strip()
    return " / ".join(s.strip() for s in text[-lines:])


def read_log_tail(job_dir, size=4000):
    try:
        with open(os.path.join(job_dir, LOG), "rb") as f:
            f.seek(0, 2)
            f.seek(max(0, f.tell() - size))
            return f.read().decode("utf-8", "replace")
    except OSError:
        return ""


class JobInfo:
    """What the panel shows of one job; `refresh()` re-reads only what changed on disk."""

    kind = "rfc"
    evaluates = True
    """Whether a finished job gets `core evaluate` run on it (the poller, Bake Physics)."""

    def __init__(self, job_dir):
        self.job_dir = os.path.abspath(job_dir)
        self.name = os.path.basename(self.job_dir)
        self.meta = _read_json(os.path.join(self.job_dir, META)) or {}
        self.config = _read_json(os.path.join(self.job_dir, JOB_CONFIG)) or {}
        self.state, self.message, self.pid = STARTING, "", None
        self.records, self.evals = [], []
        self._progress_key = self._evals_key = None
        self.curve_version = 0
        self.refresh()

    @property
    def budget(self):
        saved = _read_json(os.path.join(self.job_dir, "config.json")) or self.config
        return (saved or {}).get("budget") or {}

    @property
    def last(self):
        return self.records[-1] if self.records else {}

    @property
    def fraction(self):
        """0..1 of the budget used (the largest of the limits set)."""
        rec, b = self.last, self.budget
        if self.state == DONE:
            return 1.0
        parts = [0.0]
        if b.get("minutes"):
            wall_s = rec.get("wall_s") or 0.0
            # past its minutes a job still running is in overtime (it has not played its clip whole)
            minutes = b["max_minutes"] if b.get("max_minutes") and wall_s > 60.0 * b["minutes"] else b["minutes"]
            parts.append(wall_s / (60.0 * minutes))
        if b.get("iterations"):
            parts.append((rec.get("iteration") or 0) / b["iterations"])
        if b.get("samples"):
            parts.append((rec.get("samples") or 0) / b["samples"])
        return float(min(1.0, max(parts)))

    @property
    def eta_s(self):
        return None if self.state in FINAL else self.last.get("eta_s")

    @property
    def has_policy(self):
        return os.path.exists(os.path.join(self.job_dir, "policy.pt"))

    @property
    def can_bake(self):
        """Whether Bake Physics has a policy to play: the best so far (also while the job
        runs: a user may stop it once it is good enough) or the final one."""
        return policy_file(self.job_dir) is not None

    @property
    def can_resume(self):
        return self.state in (CANCELLED, FAILED) and os.path.exists(os.path.join(self.job_dir, "checkpoint.pt"))

    @property
    def latest_eval(self):
        """The newest record of evals.jsonl ({} before the first evaluation)."""
        return self.evals[-1] if self.evals else {}

    @property
    def best_eval(self):
        """The record of the best evaluation so far (the last one flagged best; best.pt is its policy)."""
        return quality.best_of(self.evals)

    def refresh(self):
        """Re-read status.json and new progress lines; returns True when something changed."""
        before = (self.state, self.message, len(self.records), len(self.evals))
        status = _read_json(os.path.join(self.job_dir, "status.json"))
        launched = None
        try:
            with open(os.path.join(self.job_dir, PIDFILE)) as f:
                launched = int(f.read().strip() or 0)
        except (OSError, ValueError):
            pass
        self._read_progress()
        if status is None:
            self.pid = launched
            if launched and pid_alive(launched, self.job_dir):
                self.state, self.message = STARTING, "starting the worker..."
            elif launched:
                self.state = FAILED
                self.message = "the worker stopped before training began: " + _last_error(read_log_tail(self.job_dir))
            else:
                self.state, self.message = FAILED, "never started (no worker.pid)"
        else:
            state, self.pid = status.get("state"), status.get("pid") or launched
            self.message = status.get("error") or ""
            if state in ("queued", "running"):
                alive = pid_alive(self.pid, self.job_dir) or (launched and launched != self.pid
                                                              and pid_alive(launched, self.job_dir))
                if alive:
                    self.state = RUNNING
                else:
                    self.state = FAILED
                    tail = _last_error(read_log_tail(self.job_dir))
                    self.message = f"the worker (pid {self.pid}) died while training (last words: {tail})"
            else:
                self.state = state if state in FINAL else FAILED
                if launched and self.pid != launched and pid_alive(launched, self.job_dir):
                    self.state, self.message = STARTING, "resuming..."  # a resume that has not written status yet
        return before != (self.state, self.message, len(self.records), len(self.evals))

    def relaunch(self, python, threads=1):
        """Start the worker again with --resume (Resume Training)."""
        return launch(self.job_dir, python, resume=True, threads=threads)

    def _read_progress(self):
        changed = False
        for name, attr, key_attr in (("progress.jsonl", "records", "_progress_key"), (EVALS, "evals", "_evals_key")):
            path = os.path.join(self.job_dir, name)
            key = file_key(path)
            if key != getattr(self, key_attr):
                setattr(self, key_attr, key)
                setattr(self, attr, read_jsonl(path) if key is not None else [])
                changed = True
        if changed:
            self.curve_version += 1

    def curve_points(self):
        """(samples, imitation return) of the iterations that had finished episodes."""
        pts = [(r.get("samples") or 0, r.get("imitation_return")) for r in self.records]
        return [(s, v) for s, v in pts if v is not None]

    def curve_args(self):
        """Keyword arguments of plot.curve_image: the return and the evaluations' MPJPE against
        training minutes (samples for records without wall_s), the minutes budget as the x range."""
        recs = [r for r in self.records if r.get("imitation_return") is not None]
        timed = all(r.get("wall_s") is not None for r in recs + self.evals)
        budget_s = 60.0 * (self.budget.get("minutes") or 0.0)
        span_s = max([budget_s] + [r["wall_s"] for r in recs + self.evals if timed])
        unit = 60.0 if span_s >= 120 else 1.0  # under two minutes (tests, short jobs), seconds read better
        x = (lambda r: r["wall_s"] / unit) if timed else (lambda r: r.get("samples") or 0)
        best = self.best_eval
        evals = [(x(e), e.get("mpjpe_mm"), bool(e.get("success")), e is best) for e in self.evals]
        args = {"points": [(x(r), r["imitation_return"]) for r in recs], "evals": evals}
        if timed:
            args.update(x_label=f"TRAINING TIME ({'MIN' if unit == 60 else 'S'})", x_kind="time",
                         x_max=budget_s / unit or None)
        return args

    def curve_pixels(self, scale=1):
        """The learning curve as RGBA pixels at PANEL_SIZE times scale."""
        w, h = plot.PANEL_SIZE
        return plot.curve_image(width=w * scale, height=h * scale, scale=scale, **self.curve_args())

    def write_curve_png(self, scale=2):
        """Draw the learning curve into job_dir/learning_curve.png (2x: a file to open and read at
        leisure; the panel draws its own 1x pixels); returns its path."""
        return png.write_png(os.path.join(self.job_dir, CURVE_PNG), self.curve_pixels(scale))

    def summary_line(self):
        rec = self.last
        bits = [self.state]
        if rec:
            bits.append(f"it {rec.get('iteration')}, {rec.get('samples'):,} samples")
            if rec.get("imitation_return") is not None:
                bits.append(f"return {rec['imitation_return']:.2f}")
        if self.evals:
            bits.append(quality.short(self.latest_eval))
        eta = self.eta_s
        if eta is not None and self.state == RUNNING:
            bits.append(f"ETA {format_seconds(eta)}")
        if evaluating(self.job_dir):
            bits.append("evaluating")
        sampler = (self.config or {}).get("sampler") or {}
        if sampler.get("backend") == "ray":
            bits.append(f"on Ray, {sampler.get('workers', 1)} workers")
        elif sampler.get("backend") == "processes":
            bits.append(f"{sampler.get('workers', 1)} worker processes")
        return ", ".join(bits)


def file_key(path):
    """(size, mtime) of a file, or None when it is missing: what tells a re-read is needed."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    return st.st_size, st.st_mtime_ns


def read_jsonl(path):
    """The complete JSON lines of a progress file (a line still being written is left out, a
    damaged one skipped: core.jobs.progress.read_progress reads it the same way)."""
    out = []
    try:
        with open(path, errors="replace") as f:
            for line in f:
                if not line.endswith("\n"):
                    break
                try:
                    out.append(json.loads(line))
                except ValueError:
                    continue
    except OSError:
        pass
    return out


def open_job(job_dir):
    """The JobInfo of a job folder: a motion-synthesizer job (synth_jobs.SynthJobInfo) or an RFC one."""
    cfg = _read_json(os.path.join(job_dir, JOB_CONFIG)) or {}
    if cfg.get("kind") == "synth":
        from .synth_jobs import SynthJobInfo

        return SynthJobInfo(job_dir)
    return JobInfo(job_dir)


format_seconds = quality.clock
"""Seconds as M:SS or H:MM:SS (ETA, training time)."""


def scan(jobs_root):
    """JobInfo of every job folder under jobs_root (newest first)."""
    if not jobs_root or not os.path.isdir(jobs_root):
        return []
    out = []
    for name in os.listdir(jobs_root):
        path = os.path.join(jobs_root, name)
        if os.path.isdir(path) and any(os.path.exists(os.path.join(path, f)) for f in (JOB_CONFIG, "status.json")):
            out.append(open_job(path))
    out.sort(key=lambda j: os.path.getmtime(j.job_dir), reverse=True)
    return out


def cancel(info):
    """SIGTERM the worker (it checkpoints and exits with status cancelled); returns True if sent."""
    pid = info.pid
    if not pid or not pid_alive(pid, info.job_dir):
        return False
    try:
        os.kill(int(pid), signal.SIGTERM)
    except (ProcessLookupError, PermissionError):
        return False
    return True


def wait(info, on_progress=None, poll_s=0.5, timeout_s=None, cancel_after_iterations=None, on_eval=None):
    """Block until the job reaches a final state (the path for background mode and batch).

    on_progress(info, record) is called for each new progress line, on_eval(info, record)
    for each new evaluation (evals.jsonl). Returns the JobInfo.
    """
    seen, seen_evals = len(info.records), len(info.evals)
    t0 = time.monotonic()
    while True:
        info.refresh()
        for rec in info.records[seen:]:
            if on_progress:
                on_progress(info, rec)
        seen = len(info.records)
        for rec in info.evals[seen_evals:]:
            if on_eval:
                on_eval(info, rec)
        seen_evals = len(info.evals)
        if cancel_after_iterations and seen >= cancel_after_iterations and info.state == RUNNING:
            cancel(info)
            cancel_after_iterations = None
        if info.state in FINAL:
            proc = _children.get(info.job_dir)
            if proc is not None:
                try:
                    proc.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    pass
            if info.refresh():  # a final state written just before exit
                pass
            return info
        if timeout_s is not None and time.monotonic() - t0 > timeout_s:
            raise TimeoutError(f"{info.job_dir}: still {info.state} after {timeout_s:.0f} s")
        time.sleep(poll_s)


def eval_line(info, rec):
    """One line per evaluation for batch output: the figures, and whether it is the new best."""
    return (f"[rfc] {info.name}: eval {quality.when(rec)}: {quality.outcome(rec)}, MPJPE {quality.mpjpe_figures(rec)}, "
            f"residual force {quality.force_figures(rec)}" + (", the best so far" if rec.get("best") else ""))


def progress_line(info, rec):
    """One line per iteration for batch output."""
    ret = rec.get("imitation_return")
    eta = rec.get("eta_s")
    return (f"[rfc] {info.name}: iteration {rec.get('iteration')}  samples {rec.get('samples')}  "
            f"return {'-' if ret is None else f'{ret:.3f}'}  {100 * info.fraction:3.0f}%  "
            f"ETA {format_seconds(eta) if eta is not None else '-'}")
