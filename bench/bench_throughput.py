"""Throughput: environment policy steps per second against raw mj_step of the same model.

For each N (envs) and thread count, measured side by side in one process, rounds interleaved
(env, env without policy, raw pool, raw rollout, then again...) so machine noise hits all:

  env+policy   the training collection path, core.ppo.rollout.Collector.collect: normalizer
               update, PPO policy sample + value (torch), ImitationEnv.step (residual wrench,
               mj_step, kinematics, observations, reward terms, auto-reset)
  env only     ImitationEnv.step with fixed random actions (no torch), to split the cost
  raw pool     mj_step(m, d, nstep=15) on N MjData of the same model, over the same
               ThreadPoolExecutor chunks as the env (serial loop for 1 thread); each round
               starts from a copy of the env's current states (mjSTATE_INTEGRATION: with their
               last PD targets, held), so both step the same kind of poses, contacts and falls;
               in blocks of 16 policy steps, each from a fresh copy of the env's states
  processes    (threads > 1) the same collection with the envs split over `threads` worker
               processes of 1 thread each (core.sampling.ProcessSampler: weights out and
               rollouts back over pipes every round, counted), so the per-step Python runs
               in parallel too
  raw rollout  mujoco.rollout.Rollout(nthread=T).rollout(...) of the same N states x 15
               steps per policy step (nthread=0, the calling thread, for 1 thread). It zeroes
               the solver warm start of each state (its output state has none to pass back;
               with initial_warmstart its result equals mj_step's bit for bit) and writes
               (N, 15, nstate) states; writing them back into the env's MjData is not counted.

Figures are policy steps (one action = 15 substeps) per second: all steps of a method over
the time of all its rounds. A round is one training iteration of the fast preset (4096
samples, with its weight sync on the processes backend); rounds interleave, so that a change
in the machine's load between rounds hits every method alike.
Target (issue 3): env+policy / raw pool >= 0.7 (for threads > 1 the better of the two ways
to use the cores: threads in one process, or processes).

Run: .venv/bin/python bench/bench_throughput.py [--envs 8 16 32] [--threads 1 2] [--rounds 4]
     [--samples-per-round 4096] [--mode implicit] [--profile]
"""
import argparse
import cProfile
import io
import os
import pstats
import sys
import time
from concurrent.futures import ThreadPoolExecutor

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from mujoco import rollout as mj_rollout  # noqa: E402

from core.cli import default_mocap_dir  # noqa: E402
from core.envs.config import EnvConfig, RewardConfig  # noqa: E402
from core.envs.imitation import ImitationEnv  # noqa: E402
from core.humanoid import build  # noqa: E402
from core.mocap import load  # noqa: E402
from core.ppo.config import ppo_config  # noqa: E402
from core.ppo.rollout import Collector  # noqa: E402
from core.ppo.trainer import PPO  # noqa: E402
from core.reference import make_reference  # noqa: E402
from core.sampling import SamplerConfig, make_sampler  # noqa: E402
from core.training import env_shards, resolve  # noqa: E402

STATE = mujoco.mjtState.mjSTATE_INTEGRATION
FULL = mujoco.mjtState.mjSTATE_FULLPHYSICS
RAW_BLOCK = 16
"""Raw policy steps from one copy of the env's states (about half a second of motion)."""
SORT = os.environ.get("BENCH_PROFILE_SORT", "tottime")


def problem(clip_path, asf_path):
    clip = load(clip_path, asf=asf_path)
    hum = build(clip)
    return hum, make_reference(clip, hum)


class RawPool:
    """N MjData stepped with mj_step(nstep) over the env's thread chunks."""

    def __init__(self, model, n, threads, nstep):
        self.m, self.nstep = model, nstep
        self.datas = [mujoco.MjData(model) for _ in range(n)]
        self.pool = ThreadPoolExecutor(threads) if threads > 1 and n > 1 else None
        self.chunks = np.array_split(np.arange(n), min(threads, n))
        self.buf = np.empty(mujoco.mj_stateSize(model, STATE))

    def copy_from(self, datas):
        for src, dst in zip(datas, self.datas):
            mujoco.mj_getState(self.m, src, self.buf, STATE)
            mujoco.mj_setState(self.m, dst, self.buf, STATE)

    def _run(self, chunk):
        m, n = self.m, self.nstep
        for i in chunk:
            mujoco.mj_step(m, self.datas[i], nstep=n)

    def step(self):
        if self.pool is None:
            self._run(range(len(self.datas)))
        else:
            list(self.pool.map(self._run, self.chunks))

    def close(self):
        if self.pool is not None:
            self.pool.shutdown()


class RawRollout:
    """The same stepping through mujoco.rollout: one call of N states x nstep per policy step."""

    def __init__(self, model, n, threads, nstep):
        self.m, self.n, self.nstep = model, n, nstep
        self.nthread = threads if threads > 1 else 0
        self.runner = mj_rollout.Rollout(nthread=self.nthread)
        self.datas = [mujoco.MjData(model) for _ in range(max(1, self.nthread))]
        self.nstate = mujoco.mj_stateSize(model, FULL)
        self.state0 = np.empty((n, self.nstate))
        self.control = np.empty((n, 1, model.nu))
        self.out = np.empty((n, nstep, self.nstate))

    def copy_from(self, datas):
        for i, d in enumerate(datas):
            mujoco.mj_getState(self.m, d, self.state0[i], FULL)
            self.control[i, 0] = d.ctrl

    def step(self):
        self.runner.rollout(self.m, self.datas, self.state0, self.control, nstep=self.nstep, state=self.out)
        self.state0[:] = self.out[:, -1]

    def close(self):
        self.runner.close()


def timed(fn, steps):
    """(wall seconds, process CPU seconds) of `steps` calls of fn."""
    t, c = time.perf_counter(), time.process_time()
    for _ in range(steps):
        fn()
    return time.perf_counter() - t, time.process_time() - c


def process_sampler(hum, ref, clip_files, n, workers, mode, seed):
    """The training job's sampler with n envs over `workers` processes of one thread each."""
    job = resolve({"clip": clip_files[0], "asf": clip_files[1], "seed": seed,
                   "env": {"num_envs": n, "num_threads": 1, "residual_mode": mode}})
    return make_sampler(SamplerConfig(backend="processes", workers=workers), env_shards(job, hum, ref),
                        ppo_config("fast", seed=seed))


def timed_from(datas, raw, steps):
    """(wall, CPU seconds) of `steps` raw steps in blocks of RAW_BLOCK, each block restarting
    from the env's current states (untimed copy): held PD targets make poses sag and fall
    within a second, and fallen bodies in contact step at another cost than live ones."""
    wall = cpu = 0.0
    for lo in range(0, steps, RAW_BLOCK):
        raw.copy_from(datas)
        w, c = timed(raw.step, min(RAW_BLOCK, steps - lo))
        wall, cpu = wall + w, cpu + c
    return wall, cpu


def measure(hum, ref, n, threads, mode, rounds, samples_per_round, clip_files, seed=0):
    """One (N, threads): {name: policy steps per second over all rounds}, and the per-round
    ratios env+policy / raw pool (their spread shows how much the machine's load moved)."""
    env = ImitationEnv(hum, ref, EnvConfig(num_envs=n, num_threads=threads, residual_mode=mode), RewardConfig(),
                       seed=seed)
    agent = PPO(env.obs_dim, env.act_dim, ppo_config("fast", seed=seed))
    collector = Collector(env, agent)
    collector.reset(seed=seed)
    # At least 16 steps per collect() call: it ends with one value-net call for bootstrapping.
    steps = max(16, -(-samples_per_round // n))
    pool = RawPool(env.model, n, threads, env.substeps)
    roll = RawRollout(env.model, n, threads, env.substeps)
    rng = np.random.default_rng(seed)
    actions = (0.1 * rng.standard_normal((n, env.act_dim))).astype(np.float32)
    secs = {"env+policy": [], "env only": [], "raw pool": [], "raw rollout": []}
    procs = None
    if threads > 1:
        procs = process_sampler(hum, ref, clip_files, n, threads, mode, seed)
        procs_agent = PPO(procs.obs_dim, procs.act_dim, ppo_config("fast", seed=seed), log_std=procs.log_std)
        procs.reset(seed=seed)
        secs["processes"] = []
    cpu = {k: [] for k in secs}

    def record(name, wall_cpu):
        secs[name].append(wall_cpu[0])
        cpu[name].append(wall_cpu[1])

    try:
        collector.collect(4)  # warm-up: torch, thread pools, caches
        pool.copy_from(env.datas)
        pool.step()
        roll.copy_from(env.datas)
        roll.step()
        if procs is not None:
            procs.collect(procs_agent, 4)
        for _ in range(rounds):
            record("env+policy", timed(lambda: collector.collect(steps), 1))
            record("env only", timed(lambda: env.step(actions), steps))
            collector.obs = env._observe(env._gather())  # the env-only steps moved the envs on
            record("raw pool", timed_from(env.datas, pool, steps))
            record("raw rollout", timed_from(env.datas, roll, steps))
            if procs is not None:
                record("processes", timed(lambda: procs.collect(procs_agent, steps), 1))
    finally:
        if procs is not None:
            procs.close()
        pool.close()
        roll.close()
        if env.pool is not None:
            env.pool.shutdown()
    rates = {k: rounds * n * steps / sum(v) for k, v in secs.items()}
    rates.setdefault("processes", float("nan"))
    per_round = [r / e for e, r in zip(secs["env+policy"], secs["raw pool"])]
    cpu_ratio = sum(cpu["raw pool"]) / sum(cpu["env+policy"])
    return rates, per_round, cpu_ratio


def profile(hum, ref, n, threads, mode, samples, seed=0):
    """cProfile of the env+policy collection path (main thread only: time spent waiting on
    the stepping threads shows up under the pool's map/result)."""
    env = ImitationEnv(hum, ref, EnvConfig(num_envs=n, num_threads=threads, residual_mode=mode), RewardConfig(),
                       seed=seed)
    agent = PPO(env.obs_dim, env.act_dim, ppo_config("fast", seed=seed))
    collector = Collector(env, agent)
    collector.reset(seed=seed)
    collector.collect(4)
    prof = cProfile.Profile()
    prof.enable()
    collector.collect(max(1, samples // n))
    prof.disable()
    out = io.StringIO()
    pstats.Stats(prof, stream=out).sort_stats(SORT).print_stats(25)
    print(f"\ncProfile, env+policy, N={n}, threads={threads}, {max(1, samples // n) * n} samples (sorted by {SORT}; "
          f"BENCH_PROFILE_SORT=cumulative for the call tree):")
    print(out.getvalue())


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--envs", type=int, nargs="+", default=[8, 16, 32])
    p.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    p.add_argument("--rounds", type=int, default=4, help="interleaved rounds of each measurement")
    p.add_argument("--samples-per-round", type=int, default=4096, help="policy steps (all envs) per round "
                   "(at least 16 per env)")
    p.add_argument("--mode", choices=("off", "implicit", "explicit"), default="implicit")
    p.add_argument("--clip", help="AMC/BVH clip (default CMU 05_06 with 08.asf, the paper humanoid)")
    p.add_argument("--asf")
    p.add_argument("--profile", action="store_true", help="also cProfile the env+policy path at the largest N")
    args = p.parse_args()

    clip, asf = args.clip, args.asf
    if clip is None:
        root = default_mocap_dir()
        if root is None:
            sys.exit("no ../shared/mocap (or $RFC_MOCAP): pass --clip")
        clip, asf = os.path.join(root, "cmu", "amc", "05_06.amc"), os.path.join(root, "cmu", "asf", "08.asf")
    hum, ref = problem(clip, asf)
    m = hum.model
    print(f"model: {os.path.basename(clip)}, nq {m.nq}, nv {m.nv}, nu {m.nu}, {m.opt.timestep * 1e3:.3f} ms x 15 "
          f"substeps per policy step; residual mode {args.mode}; mujoco {mujoco.__version__}; "
          f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} at start")
    print(f"policy steps per second over {args.rounds} interleaved rounds of >= {args.samples_per_round} steps "
          f"(all envs) per method; ratio = env+policy / raw pool (total, and the range over rounds);\n"
          f"cpu ratio = the same from process CPU time (what the ratio would be on an idle machine with 1 thread; "
          f"with 2 it also counts the cost of the thread hand-offs);\n"
          f"env only = env.step without torch / raw pool; rollout/pool = raw rollout / raw pool;\n"
          f"processes = the env+policy collection over `thr` worker processes of 1 thread (thr > 1), "
          f"proc ratio = processes / raw pool")
    head = f"{'N':>3} {'thr':>3} | {'env+policy':>10} {'env only':>9} {'raw pool':>9} {'raw rollout':>11} | " \
           f"{'ratio':>5} {'(rounds)':>9} {'cpu ratio':>9} {'env only':>8} {'rollout/pool':>12} | " \
           f"{'processes':>9} {'proc ratio':>10}"
    print(head)
    print("-" * len(head))
    t0 = time.perf_counter()
    for threads in args.threads:
        for n in args.envs:
            r, per_round, cpu_ratio = measure(hum, ref, n, threads, args.mode, args.rounds, args.samples_per_round,
                                              (clip, asf))
            print(f"{n:3d} {threads:3d} | {r['env+policy']:10.0f} {r['env only']:9.0f} {r['raw pool']:9.0f} "
                  f"{r['raw rollout']:11.0f} | {r['env+policy'] / r['raw pool']:5.2f} "
                  f"{min(per_round):4.2f}-{max(per_round):4.2f} {cpu_ratio:9.2f} {r['env only'] / r['raw pool']:8.2f} "
                  f"{r['raw rollout'] / r['raw pool']:12.2f} | {r['processes']:9.0f} "
                  f"{r['processes'] / r['raw pool']:10.2f}", flush=True)
    print(f"({time.perf_counter() - t0:.0f} s; load average {os.getloadavg()[0]:.2f} at the end; the machine is "
          f"shared, so absolute figures move with its load, the side-by-side ratios much less)")
    if args.profile:
        profile(hum, ref, max(args.envs), max(args.threads), args.mode, 4 * args.samples_per_round)


if __name__ == "__main__":
    main()
