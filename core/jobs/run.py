"""`run_training`: the training loop of a job directory, stoppable and resumable.

    result = run_training(env_factory, ppo_config, Budget(minutes=10), "jobs/ballet",
                          resume=False, job_config=cfg_without_budget, on_iteration=print)

Per iteration: collect samples_per_iter steps, PPO update, append a progress line, write
the checkpoint (atomically), refresh status.json. Iterations are numbered from 1; the
checkpoint records iteration, samples and training seconds, so a resumed job continues
the same numbering and counts, with optimizer, normalizer and RNG state restored. With
`sampler.overlap` the next iteration's collection starts before the update (with the weights
the update starts from) and runs while it does; the update then learns from data one update
old (PPO.update(lagged=True)). A resume, or a session's first iteration, collects first.

Stopping:
  - SIGTERM/SIGINT: the iteration in flight is abandoned at the next env step or
    minibatch (its samples are dropped; the checkpoint on disk, written after every
    iteration, is the one a resume continues from); policy.pt is written from that
    checkpoint, status `cancelled`, and the function returns normally (worker exits 0).
  - SIGKILL / power loss: nothing to do here; the last checkpoint is at most one
    iteration old; `resume=True` drops progress lines newer than it and carries on.
  - an exception: status `failed` with the message (and traceback), then re-raised.
  - budget reached: policy.pt, status `done`.

Resuming with a changed PPO config or job_config is refused (ConfigError naming the
changed keys); the budget may change (e.g. to train longer). To go on with other settings
(longer episodes, a lower learning rate), start a new job with `init_from`: a warm start
from another job's last checkpoint, or its best policy (`init_policy="best"`): networks and
normalizer; fresh optimizer, numbering from 1. A resume with no checkpoint yet (killed while
starting) starts from scratch. Env episodes restart on resume (the simulator state mid-episode is not
checkpointed); each sampling worker's random streams (episodes, action noise) continue via
the sampler's state_dict (core.sampling).
"""
import dataclasses
import os
import pathlib
import sys
import time
import traceback

from ..config_util import ConfigError, config_hash, to_dict
from ..ppo.config import HASH_EXCLUDE, PPOConfig
from ..ppo.trainer import PPO
from ..sampling import make_sampler
from . import status as st
from .budget import Budget
from .checkpoint import (has_checkpoint, load_checkpoint, load_for_resume, load_policy, policy_file, save_checkpoint,
                         save_policy)
from .evals import EvalLog, clear_evals, quality_key, read_evals, truncate_evals
from .lock import JobLock
from .progress import append_progress, clear_progress, truncate_progress
from .signals import StopFlag


@dataclasses.dataclass
class TrainResult:
    state: str  # done | cancelled
    iteration: int
    samples: int
    elapsed_s: float
    job_dir: pathlib.Path


def _fingerprint(ppo_config, job_config):
    ppo = {k: v for k, v in to_dict(ppo_config).items() if k not in HASH_EXCLUDE}
    return {"ppo": ppo, "job": to_dict(job_config or {})}


def _diff(a, b, prefix="", added_ok=False):
    """Dotted keys whose values differ between two nested dicts; added_ok: keys that only b
    has do not count (settings added to the code after a was written)."""
    keys = []
    for k in sorted(set(a) | set(b)):
        if added_ok and k not in a:
            continue
        va, vb = a.get(k), b.get(k)
        if isinstance(va, dict) and isinstance(vb, dict):
            keys += _diff(va, vb, f"{prefix}{k}.", added_ok)
        elif va != vb:
            keys.append(f"{prefix}{k}")
    return keys


def check_resumable(job_dir, meta, cfg_hash, fingerprint):
    """ConfigError naming the keys that differ when checkpoint `meta` was written with other
    settings than (cfg_hash, fingerprint). A setting added to the code since the checkpoint is
    no difference: the job's loader gives it the value the job had (e.g.
    core.synthesis.job.resolve_dual for saved jobs, a new field's default)."""
    old = meta.get("fingerprint")
    if meta["config_hash"] != cfg_hash and (old is None or _diff(old, fingerprint, added_ok=True)):
        changed = _diff(old or {}, fingerprint)
        raise ConfigError(
            f"{job_dir}: cannot resume, the settings differ from the checkpoint's: "
            f"{', '.join(changed) or 'unknown'}; use the original settings or a new job directory")


def _load_compatible(job_dir, cfg_hash, fingerprint):
    """(checkpoint to resume from or None if there is none yet, note: None or the line saying
    that checkpoint.pt was damaged and the previous one is used); ConfigError if it was
    written with other settings, naming the keys that differ."""
    if not has_checkpoint(job_dir):
        return None, None
    saved, note = load_for_resume(job_dir)
    check_resumable(job_dir, saved[0], cfg_hash, fingerprint)
    return saved, note


WARM_POLICIES = ("last", "best")
"""What a warm start takes from its job (init_policy): its last checkpoint's policy, or best.pt."""


def _load_warm_start(init_from, policy="last"):
    """(meta, ppo state) to start from: the networks of job `init_from`'s last checkpoint; with
    policy "best", its best.pt's policy and normalizer in their place (and best's iteration and
    samples in meta). The value net stays the checkpoint's (best.pt holds none): a later
    policy's value function, a close start that the first updates correct.
    FileNotFoundError if the job has no checkpoint (or no best.pt when asked for it)."""
    if policy not in WARM_POLICIES:
        raise ValueError(f"init_policy {policy!r}: choose {' or '.join(WARM_POLICIES)}")
    if not has_checkpoint(init_from):
        raise FileNotFoundError(f"{init_from}: no checkpoint to start from (init_from needs a trained job directory)")
    meta, ppo_state, _ = load_checkpoint(init_from)
    if policy == "best":
        best = load_policy(policy_file(init_from, "best")[0])
        ppo_state = dict(ppo_state, **best.state_dict())
        meta = dict(meta, **{k: best.meta[k] for k in ("iteration", "samples") if k in best.meta})
    return meta, ppo_state


def _explore_as(ppo, curriculum):
    """The policy's log std as the curriculum has it now (when it has one to switch to)."""
    if curriculum.log_std() is not None:
        ppo.set_log_std(curriculum.log_std())


def _check_dims(init_from, meta, sampling):
    if (meta["obs_dim"], meta["act_dim"]) != (sampling.obs_dim, sampling.act_dim):
        raise ConfigError(f"{init_from}: its policy sees {meta['obs_dim']} observations and acts on {meta['act_dim']}; "
                          f"this job's env has {sampling.obs_dim} and {sampling.act_dim}")


def run_training(env_factory, ppo_config: PPOConfig, budget: Budget, job_dir, *args, **kwargs):
    """Train in `job_dir` (see _run_training for the arguments), one worker at a time: while
    another process trains the job, JobBusyError before anything is touched (lock.py)."""
    pathlib.Path(job_dir).mkdir(parents=True, exist_ok=True)
    with JobLock(job_dir):
        return _run_training(env_factory, ppo_config, budget, job_dir, *args, **kwargs)


def _run_training(env_factory, ppo_config: PPOConfig, budget: Budget, job_dir, resume=False,
                 job_config=None, on_iteration=None, stop_flag=None, sampler=None, init_from=None,
                 init_policy="last", evaluate=None, eval_interval_s=30.0, eval_key=quality_key, curriculum=None):
    """Train in `job_dir` until `budget` or a stop signal; returns a TrainResult.

    env_factory: () -> VecEnv (see core.ppo.rollout), or an EnvShards recipe (needed for more
                 than one sampling worker); built after status `running`.
    ppo_config:  PPOConfig (seed, threads, all learning settings).
    budget:      Budget(samples=..., minutes=..., iterations=...).
    job_dir:     directory (created if missing); must not hold a checkpoint unless resume.
    resume:      continue from job_dir/checkpoint.pt.
    job_config:  the rest of the job's settings (env, reward, clip; not the budget), a dict
                 or dataclass of JSON-able values: stored in the checkpoint, compared on resume.
    on_iteration: optional callback(record) after each iteration (e.g. print in headless mode).
    stop_flag:   optional StopFlag-like object (is_set()) to stop from another thread.
    sampler:     SamplerConfig (core.sampling): local or Ray, number of workers; None = local, 1.
    init_from:   optional job directory whose checkpoint's networks start a new job (ignored
                 when resuming: the job's own checkpoint has them by then).
    init_policy: "last" (the checkpoint's policy) or "best" (init_from's best.pt: what it plays).
    evaluate:    optional policy -> metrics (core.evaluate): played after the first iteration,
                 every eval_interval_s seconds of training and at the end; evals.jsonl and
                 best.pt (core.jobs.evals). Its time counts as training time: the user waits it.
    eval_key:    metrics -> sort key of "best", larger is better (core.jobs.evals.quality_key).
    curriculum:  optional core.jobs.curriculum.ResidualCurriculum: the residual weight the
                 workers train at, moved by each evaluation (needs `evaluate`), and the log
                 std the policy switches to once an evaluation plays the clip whole; a resume
                 recomputes both from evals.jsonl.
    """
    if curriculum is not None and evaluate is None:
        raise ValueError("a residual curriculum moves with the evaluations: it needs `evaluate`")
    job_dir = pathlib.Path(job_dir)
    job_dir.mkdir(parents=True, exist_ok=True)
    fingerprint = _fingerprint(ppo_config, job_config)
    cfg_hash = config_hash(fingerprint)
    # Refusals come before status.json is touched: a mistaken call leaves the job as it was.
    saved, note = _load_compatible(job_dir, cfg_hash, fingerprint) if resume else (None, None)
    if note:  # checkpoint.pt was damaged: say so where the user looks (stderr = worker.log, status.json)
        print(f"warning: {note}", file=sys.stderr, flush=True)
    if not resume and has_checkpoint(job_dir):
        raise FileExistsError(f"{job_dir} already holds a checkpoint: resume it, or use a new job directory")
    warm, warm_origin = None, None  # the warm start's (meta, ppo state), and where it came from
    if saved is not None:
        warm_origin = saved[0].get("init_from")
    elif init_from:
        warm = _load_warm_start(init_from, init_policy)
        warm_origin = {"job_dir": os.path.abspath(init_from), "policy": init_policy,
                       "iteration": warm[0]["iteration"], "samples": warm[0]["samples"]}
    sampling = None  # the Sampler: the environments of all its shards, wherever they run
    with StopFlag() as signal_flag:
        stop = (lambda: signal_flag.is_set() or stop_flag.is_set()) if stop_flag else signal_flag.is_set
        st.write_status(job_dir, st.RUNNING, pid=os.getpid(), warning=note)
        try:
            sampling = make_sampler(sampler, env_factory, ppo_config)
            ppo = PPO(sampling.obs_dim, sampling.act_dim, ppo_config, log_std=sampling.log_std)
            if saved is not None:
                meta, ppo_state, env_state = saved
                ppo.load_state_dict(ppo_state)
                sampling.load_state_dict(env_state)
                iteration, samples, elapsed = meta["iteration"], meta["samples"], meta["elapsed_s"]
                truncate_progress(job_dir, iteration)
                truncate_evals(job_dir, iteration)
                if curriculum is not None:
                    curriculum.replay(read_evals(job_dir))
                    _explore_as(ppo, curriculum)  # an evaluation may be newer than the checkpoint
                sampling.reset(seed=None)  # new episodes, the envs' RNG streams continue
            else:
                if warm is not None:
                    _check_dims(init_from, warm[0], sampling)
                    ppo.load_weights(warm[1])
                iteration, samples, elapsed = 0, 0, 0.0
                clear_progress(job_dir)
                clear_evals(job_dir)
                sampling.reset(seed=ppo_config.seed)

            def meta_now():
                return {"iteration": iteration, "samples": samples, "elapsed_s": elapsed,
                        "config_hash": cfg_hash, "fingerprint": fingerprint,
                        "obs_dim": sampling.obs_dim, "act_dim": sampling.act_dim, "num_envs": sampling.num_envs,
                        "init_from": warm_origin, "saved_at": st.now_iso()}

            if iteration == 0:
                save_checkpoint(job_dir, ppo, sampling, meta_now())  # so a resume always has a start
            evals = EvalLog(job_dir, evaluate, eval_interval_s, eval_key) if evaluate else None
            T = ppo.rollout_length(sampling.num_envs)
            aborted = False
            session_start, base_elapsed = time.monotonic(), elapsed

            def succeeded():  # Budget.max_minutes: no evaluations, no overtime
                return evals is None or evals.succeeded

            overlap = sampler is not None and sampler.overlap
            in_flight = False  # a collection started before the last update, with its weights

            def start_collection():
                sampling.start(ppo, T, controls=curriculum.controls() if curriculum else None)

            while not budget.reached(iteration, samples, elapsed, succeeded()) and not stop():
                t0 = time.monotonic()
                restarts_before = sampling.worker_restarts
                if not in_flight:
                    start_collection()
                rollout = sampling.finish(ppo, should_stop=stop)
                lagged, in_flight = in_flight, False  # one in flight was handed the weights of one update ago
                if rollout is None:
                    aborted = True
                    break
                if overlap and not budget.reached(iteration + 1, samples + rollout.num_samples, elapsed, succeeded()):
                    start_collection()  # the next iteration's data, collected while this one updates
                    in_flight = True
                t1 = time.monotonic()
                losses = ppo.update(rollout, should_stop=stop, lagged=lagged)
                if losses is None:
                    aborted = True
                    break
                t2 = time.monotonic()
                iteration += 1
                samples += rollout.num_samples
                elapsed = base_elapsed + (t2 - session_start)
                record = _record(iteration, samples, elapsed, rollout, losses, t1 - t0, t2 - t1,
                                 budget.eta_s(iteration, samples, elapsed, succeeded()),
                                 worker_restarts=sampling.worker_restarts - restarts_before)
                # Progress first, checkpoint second: a kill in between leaves a line newer
                # than the checkpoint, which a resume drops (never a gap in the numbering).
                append_progress(job_dir, record)
                save_checkpoint(job_dir, ppo, sampling, meta_now())
                st.write_status(job_dir, st.RUNNING, iteration=iteration, samples=samples)
                ends = budget.reached(iteration, samples, elapsed, succeeded())
                overtime = not ends and budget.reached(iteration, samples, elapsed)  # Budget.max_minutes
                if evals is not None and not stop() and evals.due(elapsed, ends, overtime):
                    trained_at = {"residual_weight": curriculum.weight} if curriculum else {}
                    record["eval"] = evals.run(ppo, iteration, samples, elapsed, extra=trained_at)
                    if curriculum is not None:
                        curriculum.after_eval(record["eval"])
                        _explore_as(ppo, curriculum)
                if on_iteration is not None:
                    on_iteration(record)
            if aborted:
                # Stopped inside an iteration: its samples are dropped and the in-memory state
                # (normalizer, maybe a part-done update) is newer than the checkpoint. The
                # final policy must match the checkpoint a resume continues from.
                ppo.load_state_dict(load_checkpoint(job_dir)[1])
            final = st.CANCELLED if stop() and not budget.reached(iteration, samples, elapsed, succeeded()) else st.DONE
            save_policy(job_dir, ppo, {"iteration": iteration, "samples": samples, "config_hash": cfg_hash})
            st.write_status(job_dir, final, iteration=iteration, samples=samples,
                            stopped_by_signal=signal_flag.signum)
            return TrainResult(final, iteration, samples, elapsed, job_dir)
        except KeyboardInterrupt:
            st.write_final_status(job_dir, st.CANCELLED, error="interrupted")
            raise
        except BaseException as e:
            st.write_final_status(job_dir, st.FAILED, error=f"{type(e).__name__}: {e}",
                                  traceback=traceback.format_exc())
            raise
        finally:
            if sampling is not None:
                sampling.close()


def _record(iteration, samples, elapsed, rollout, losses, rollout_s, update_s, eta_s, worker_restarts=0):
    s = rollout.stats
    return {
        "iteration": iteration,
        "samples": samples,
        "wall_s": elapsed,
        "time": time.time(),
        "imitation_return": s["imitation_return"],
        "return": s["return"],
        "episode_len": s["episode_len"],
        "episodes": s["episodes"],
        "reward_mean": s["reward_mean"],
        "residual_force_mean": s["residual_force_mean"],
        "unstable": s["unstable"],
        "steps_per_s": rollout.num_samples / max(rollout_s + update_s, 1e-9),
        "eta_s": eta_s,
        "rollout_s": rollout_s,
        "update_s": update_s,
        "worker_restarts": worker_restarts,
        **losses,
        "terms": s["terms"],
    }
