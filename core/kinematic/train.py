"""Train a kinematic forecaster in a job directory: stoppable, resumable, polled like RFC jobs.

    result = train_kinematic(job, Budget(minutes=2), "jobs/cvae", resume=False, on_iteration=print)

Files (the same names and atomic writes as core.jobs): config.json (written by the caller),
status.json, progress.jsonl, checkpoint.pt + checkpoint.json (after every iteration),
model.pt + model.json (what `load_forecaster` and forecast-eval read).

One iteration = job.steps_per_iteration Adam steps on random training windows; progress
lines: iteration (from 1), samples = windows (cumulative windows seen), wall_s (training
seconds across resumes), time, eta_s, windows_per_s, the model's loss terms averaged over
the iteration, and test_loss (same loss on a fixed batch of held-out windows, or null).
Batches and latent noise of iteration k come from generators seeded with (seed, k), so a
resumed job draws exactly what an uninterrupted one would. Budget.samples counts windows.

Stopping as core.jobs.run: SIGTERM/SIGINT (or stop_flag) abandons the iteration in flight,
model.pt is written from the last checkpoint, status `cancelled`, normal return (exit 0).
Resume refuses changed settings (ConfigError naming them); the budget may change.
"""
import dataclasses
import os
import pathlib
import time
import traceback

import numpy as np
import torch

from ..config_util import ConfigError, config_hash, to_dict
from ..jobs import status as st
from ..jobs.files import CHECKPOINT, CHECKPOINT_META, atomic_write, write_json
from ..jobs.progress import append_progress, clear_progress, truncate_progress
from ..jobs.run import check_resumable
from ..jobs.signals import StopFlag
from .dataset import DatasetError, Normalizer, Windows, load_clips, split_clips
from .models import FORMAT, MODEL_FILE, MODEL_META, make_model

TEST_BATCH = 256


@dataclasses.dataclass
class KinematicResult:
    state: str  # done | cancelled
    iteration: int
    windows: int
    elapsed_s: float
    job_dir: pathlib.Path


def _save(path, obj):
    atomic_write(path, lambda f: torch.save(obj, f))


def _load(path):
    d = torch.load(path, weights_only=True, map_location="cpu")
    if d.get("format") != FORMAT:
        raise ConfigError(f"{path}: checkpoint format {d.get('format')!r}, this version reads {FORMAT}")
    return d


def _resumable(job_dir, cfg_hash, fingerprint):
    path = job_dir / CHECKPOINT
    if not path.exists():
        return None
    saved = _load(path)
    check_resumable(job_dir, saved["meta"], cfg_hash, fingerprint)  # e.g. a cvae.past_noise added since: no difference
    return saved


def train_kinematic(job, budget, job_dir, resume=False, on_iteration=None, stop_flag=None, data=None):
    """Train `job` (KinematicJobConfig) until `budget` (core.jobs.Budget) or a stop; -> KinematicResult.

    data: an already loaded ClipData of job.data.clips (else loaded here).
    """
    job_dir = pathlib.Path(job_dir)
    job_dir.mkdir(parents=True, exist_ok=True)
    fingerprint = job.identity()
    cfg_hash = config_hash(fingerprint)
    saved = _resumable(job_dir, cfg_hash, fingerprint) if resume else None
    if not resume and (job_dir / CHECKPOINT).exists():
        raise FileExistsError(f"{job_dir} already holds a checkpoint: resume it, or use a new job directory")
    with StopFlag() as signal_flag:
        stop = (lambda: signal_flag.is_set() or stop_flag.is_set()) if stop_flag else signal_flag.is_set
        st.write_status(job_dir, st.RUNNING, pid=os.getpid())
        try:
            torch.set_num_threads(job.num_threads)
            d = job.data
            data = data or load_clips(d.clips, d.asf, d.fps, repair=d.repair, align=d.align_hinges)
            train_idx, test_idx = split_clips(data.names, d)
            mirror = training_mirror(data, train_idx) if d.mirror else None
            train_feats = [data.feats[i] for i in train_idx]
            norm = Normalizer.fit(train_feats + ([mirror(f) for f in train_feats] if mirror else []))
            train_w = Windows.from_clips(data, train_idx, d.past, d.future, d.stride, loop_short=d.loop_short_clips,
                                         mirror=mirror)
            train_w.frames = norm.encode(train_w.frames).astype(np.float32)
            test_batch = _test_batch(data, test_idx, d, norm)
            dim = data.layout.dim
            model = make_model(job, dim)
            opt = torch.optim.Adam(model.parameters(), lr=job.net.lr)
            info = {"dim": dim, "n_hinges": data.layout.n_hinges, "nq": data.layout.nq, "signature": data.signature,
                    "train_clips": [data.names[i] for i in train_idx], "test_clips": [data.names[i] for i in test_idx],
                    "test_paths": [str(data.paths[i]) for i in test_idx], "train_windows": len(train_w),
                    "skipped_short": train_w.skipped, "mirrored_windows": int(train_w.mirrored.sum()) if mirror else 0,
                    "looped_short": {n: seam.to_dict() for n, seam in train_w.looped.items()},
                    "humanoid": data.humanoid.summary()["preset"]}
            if saved is not None:
                model.load_state_dict(saved["model"])
                opt.load_state_dict(saved["optim"])
                m = saved["meta"]
                iteration, windows, elapsed = m["iteration"], m["windows"], m["elapsed_s"]
                truncate_progress(job_dir, iteration)
            else:
                iteration, windows, elapsed = 0, 0, 0.0
                clear_progress(job_dir)

            def meta_now():
                return {"iteration": iteration, "windows": windows, "samples": windows, "elapsed_s": elapsed,
                        "config_hash": cfg_hash, "fingerprint": fingerprint, "job": to_dict(job),
                        "saved_at": st.now_iso(), **info}

            def checkpoint():
                meta = meta_now()
                _save(job_dir / CHECKPOINT, {"format": FORMAT, "meta": meta, "model": model.state_dict(),
                                             "optim": opt.state_dict(), "normalizer": norm.state_dict()})
                write_json(job_dir / CHECKPOINT_META, dict(meta, format=FORMAT))

            if iteration == 0:
                checkpoint()
            bs, aborted = job.net.batch_size, False
            session_start, base_elapsed = time.monotonic(), elapsed
            while not budget.reached(iteration, windows, elapsed) and not stop():
                t0 = time.monotonic()
                rng = np.random.default_rng([job.seed, iteration])
                gen = torch.Generator().manual_seed(job.seed * 1_000_003 + iteration)
                sums = {}
                model.train()
                for _ in range(job.steps_per_iteration):
                    if stop():
                        aborted = True
                        break
                    batch = torch.from_numpy(train_w.gather(rng.integers(len(train_w), size=bs)))
                    loss, terms = model.loss(batch, gen)
                    opt.zero_grad()
                    loss.backward()
                    if job.net.grad_clip > 0:
                        torch.nn.utils.clip_grad_norm_(model.parameters(), job.net.grad_clip)
                    opt.step()
                    for k, v in terms.items():
                        sums[k] = sums.get(k, 0.0) + v
                if aborted:
                    break
                iteration += 1
                windows += job.steps_per_iteration * bs
                elapsed = base_elapsed + (time.monotonic() - session_start)
                record = {"iteration": iteration, "samples": windows, "windows": windows, "wall_s": elapsed,
                          "time": time.time(), "eta_s": budget.eta_s(iteration, windows, elapsed),
                          "windows_per_s": job.steps_per_iteration * bs / max(time.monotonic() - t0, 1e-9),
                          **{k: v / job.steps_per_iteration for k, v in sums.items()},
                          "test_loss": _test_loss(model, test_batch, job.seed)}
                append_progress(job_dir, record)  # progress first, checkpoint second (as core.jobs.run)
                checkpoint()
                st.write_status(job_dir, st.RUNNING, iteration=iteration, samples=windows)
                if on_iteration is not None:
                    on_iteration(record)
            if aborted:  # the model in memory is ahead of the checkpoint a resume continues from
                model.load_state_dict(_load(job_dir / CHECKPOINT)["model"])
            meta = meta_now()
            _save(job_dir / MODEL_FILE, {"format": FORMAT, "meta": meta, "model": model.state_dict(),
                                         "normalizer": norm.state_dict()})
            write_json(job_dir / MODEL_META, dict(meta, format=FORMAT))
            final = st.CANCELLED if stop() and not budget.reached(iteration, windows, elapsed) else st.DONE
            st.write_status(job_dir, final, iteration=iteration, samples=windows, stopped_by_signal=signal_flag.signum)
            return KinematicResult(final, iteration, windows, elapsed, job_dir)
        except KeyboardInterrupt:
            st.write_status(job_dir, st.CANCELLED, error="interrupted")
            raise
        except BaseException as e:
            st.write_status(job_dir, st.FAILED, error=f"{type(e).__name__}: {e}", traceback=traceback.format_exc())
            raise


def training_mirror(data, train_idx):
    """The core.kinematic.mirror.Mirror of a dataset's humanoid (DataConfig.mirror), from its
    training clips; DatasetError when the humanoid has no symmetry to mirror."""
    from .mirror import Mirror, MirrorError

    try:
        return Mirror.of(data.humanoid, [data.feats[i] for i in train_idx])
    except MirrorError as e:
        raise DatasetError(f"data.mirror: cannot mirror the clips of {data.names[0]}'s skeleton: {e}") from None


def _test_batch(data, test_idx, d, norm):
    """A fixed batch (<= TEST_BATCH) of normalized held-out windows, or None."""
    if not test_idx:
        return None
    try:
        w = Windows.from_clips(data, test_idx, d.past, d.future, max(1, d.stride))
    except ConfigError:
        return None
    idx = np.random.default_rng(0).permutation(len(w))[:TEST_BATCH]
    return torch.from_numpy(norm.encode(w.gather(np.sort(idx))).astype(np.float32))


def _test_loss(model, batch, seed):
    if batch is None:
        return None
    model.eval()
    with torch.no_grad():
        loss, _ = model.loss(batch, torch.Generator().manual_seed(seed))
    return loss.item()
