"""The processes backend: one worker process per shard on this machine, no Ray needed.

Each shard's RolloutWorker lives in its own process (multiprocessing, spawned: a fresh
interpreter, no forked torch or thread pools), so the shards step their simulations *and*
run their per-step Python (observations, rewards, policy inference) at the same time, one
core each, which threads in one process cannot (bench/bench_throughput.py). The learner
talks to each over a pipe: weights out, (rollout, fresh statistics, random streams) back.

A worker process that dies mid-iteration is replaced like a lost Ray actor: a new process
takes the shard's random streams of the start of the iteration and samples the shard again
(at most max_worker_restarts times per iteration). The children ignore SIGINT/SIGTERM (the
training process stops them) and exit by themselves when the training process is gone
(their pipe closes), so a killed job leaves no processes behind.
"""
import multiprocessing
import pickle
import signal
import traceback

from .sampler import Sampler
from .worker import RolloutWorker, weights_as_arrays

POLL_S = 0.2
"""How often a waiting learner checks its stop signal."""


class WorkerError(RuntimeError):
    """An exception raised inside a sampling worker process that could not travel as itself."""


def _serve(conn, env_factory, shard, workers, ppo_config, num_threads):
    """A worker process: build the shard, then answer (method, args) calls until 'close'."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    try:
        worker = RolloutWorker(env_factory, shard, workers, ppo_config, num_threads=num_threads)
        conn.send(("ok", worker.spec()))
    except Exception as e:  # noqa: BLE001 - sent to the learner, which raises it
        conn.send(("error", _portable(e)))
        return
    while True:
        try:
            name, args = conn.recv()
        except (EOFError, OSError):  # the training process is gone
            return
        if name == "close":
            worker.close()
            return
        try:
            reply = ("ok", getattr(worker, name)(*args))
        except Exception as e:  # noqa: BLE001
            reply = ("error", _portable(e))
        try:
            conn.send(reply)
        except (BrokenPipeError, ConnectionError, EOFError):
            # A cancelled learner stops waiting and closes its end mid-call: nobody to answer.
            return


def _portable(error):
    """The exception itself if it pickles (a ConfigError keeps its type), else a WorkerError."""
    try:
        pickle.dumps(error)
        return error
    except Exception:  # noqa: BLE001
        return WorkerError(f"{type(error).__name__}: {error}\n{traceback.format_exc()}")


class _Child:
    """One worker process and the learner's end of its pipe."""

    def __init__(self, ctx, env_factory, shard, workers, ppo_config, num_threads):
        self.conn, child_conn = ctx.Pipe()
        self.process = ctx.Process(target=_serve, name=f"rfc-sampler-{shard}", daemon=True,
                                   args=(child_conn, env_factory, shard, workers, ppo_config, num_threads))
        self.process.start()
        child_conn.close()
        self.pending = 1  # the spec it sends when built

    def send(self, name, *args):
        self.drain()
        self.conn.send((name, args))
        self.pending += 1

    def ready(self, timeout):
        return self.conn.poll(timeout)

    def receive(self):
        """The next answer (raises the worker's exception, or EOFError if the process died)."""
        kind, value = self.conn.recv()
        self.pending -= 1
        if kind == "error":
            raise value
        return value

    def call(self, name, *args):
        """Send one call and wait for its answer."""
        self.send(name, *args)
        return self.receive()

    def drain(self):
        """Drop answers still owed to an abandoned call (an iteration stopped mid-way)."""
        while self.pending:
            self.receive()

    def close(self):
        if self.pending:
            # An answer still owed (an overlapped job ends with a collection in flight, a
            # cancelled one mid-iteration): nothing in it is wanted, and the shard's random
            # streams are the learner's copy. A worker writing a rollout into the pipe would
            # not read "close", and it ignores SIGTERM: kill it.
            self.process.kill()
        else:
            try:
                self.conn.send(("close", ()))
            except OSError:
                pass
        self.process.join(timeout=5)
        if self.process.is_alive():
            self.process.terminate()
            self.process.join(timeout=5)
        self.conn.close()


class ProcessSampler(Sampler):
    def __init__(self, config, env_factory, ppo_config):
        super().__init__(config, ppo_config)
        self.env_factory = env_factory
        self.ctx = multiprocessing.get_context("spawn")
        self.children = []
        try:
            self.children = [self._start(k) for k in range(config.workers)]
            self._describe([c.receive() for c in self.children])
        except BaseException:
            self.close()
            raise

    def _start(self, shard):
        return _Child(self.ctx, self.env_factory, shard, self.config.workers, self.ppo_config,
                      self.config.cpus_per_worker)

    def _call_all(self, name, *args_per_child):
        for k, c in enumerate(self.children):
            c.send(name, *(a[k] for a in args_per_child))
        return [c.receive() for c in self.children]

    def reset(self, seed=None):
        self._call_all("reset", [seed] * len(self.children))

    def _replace(self, shard, error):
        self._count_restart(shard, error)
        old = self.children[shard]
        old.process.kill()
        old.process.join(timeout=5)
        child = self.children[shard] = self._start(shard)
        child.receive()  # its spec: built
        if self.worker_states[shard] is not None:
            child.call("load_state_dict", self.worker_states[shard])
        child.call("reset", None)
        return child

    def _send_sample(self, weights, T):
        self.restarts_this_iteration = 0
        weights = weights_as_arrays(weights)
        self._in_flight = (weights, T)
        for c in self.children:
            c.send("sample", weights, T)

    def _receive_sample(self, should_stop):
        (weights, T), self._in_flight = self._in_flight, None
        results = [None] * len(self.children)
        waiting = set(range(len(self.children)))
        while waiting:
            if should_stop is not None and should_stop():
                return None  # the workers finish their shard; the answers are drained later
            for k in sorted(waiting):
                child = self.children[k]
                try:
                    if not child.ready(POLL_S / len(waiting)):
                        if child.process.is_alive():
                            continue
                        raise EOFError(f"exit code {child.process.exitcode}")
                    results[k] = child.receive()
                    waiting.discard(k)
                except (EOFError, OSError) as e:  # the process died
                    self._replace(k, e).send("sample", weights, T)
        return results

    def _current_states(self):
        if any(s is None for s in self.worker_states):  # before the first iteration
            return self._call_all("state_dict")
        return self.worker_states

    def _load_states(self, states):
        self._call_all("load_state_dict", states)

    def close(self):
        for c in self.children:
            c.close()
        self.children = []
