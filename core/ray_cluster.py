"""Joining a Ray cluster (optional: `pip install -r requirements-ray.txt`).

    ray = connect("auto")            # the cluster `ray start --head` made; see README
    opts = actor_options(cpus=1)     # CPUs per sampling actor

Used by the Ray sampler (training) and the crowd's Ray tasks. Nothing here runs unless a
job asks for Ray; without Ray installed the local backend works as before.
"""
import os
import socket

from .config_util import ConfigError

INSTALL_HINT = "install the optional Ray extra: pip install -r requirements-ray.txt (ray==2.61.0)"


def require_ray():
    """The ray module, or a clear error saying how to install it."""
    try:
        import ray
    except ImportError:
        raise ConfigError(f"this job uses the Ray backend but Ray is not installed: {INSTALL_HINT}") from None
    return ray


def connect(address=None):
    """Join the cluster at `address` ('auto', 'HOST:PORT', 'ray://HOST:10001'), or, with None,
    RAY_ADDRESS if set, else start a private Ray instance on this machine. A Ray already
    initialized in this process is used as it is: whoever called ray.init must then pass
    runtime_env=runtime_env() (Ray ships local packages only at that point), as the tests do."""
    ray = require_ray()
    if ray.is_initialized():
        return ray
    address = address or os.environ.get("RAY_ADDRESS") or None
    _check_reachable(address)
    try:
        if address is None:
            init_local()
        else:
            ray.init(address=address, runtime_env=runtime_env(), include_dashboard=False, log_to_driver=False,
                     configure_logging=False)
    except ConnectionError as e:
        raise ConfigError(f"cannot reach the Ray cluster at {address!r}: {e} (start it with `ray start --head`, "
                           "see README, or leave sampler.address empty for a private instance)") from None
    return ray


def init_local(num_cpus=None, **kwargs):
    """Start a private Ray instance on this machine (the tests' ray.init(num_cpus=2), a job with
    no cluster address). Its workers run at the training process's priority: Ray's default
    nice 15 let any other busy process starve them (actors took 40 s to start on a loaded box,
    and the local/Ray comparison measured the nice level, not Ray)."""
    ray = require_ray()
    os.environ.setdefault("RAY_worker_niceness", "0")
    ray.init(num_cpus=num_cpus, runtime_env=runtime_env(), include_dashboard=False, log_to_driver=False,
             configure_logging=False, **kwargs)
    return ray


def _check_reachable(address, timeout_s=5.0):
    """A quick TCP check of a HOST:PORT or ray://HOST:PORT address: ray.init itself waits
    minutes on an address where nothing listens."""
    if not address or address in ("auto", "local"):
        return
    hostport = address.split("://", 1)[-1].rsplit("/", 1)[0]
    host, sep, port = hostport.rpartition(":")
    if not sep or not port.isdigit():
        raise ConfigError(f"Ray cluster address {address!r}: expected auto, HOST:PORT or ray://HOST:PORT")
    try:
        socket.create_connection((host, int(port)), timeout=timeout_s).close()
    except OSError as e:
        raise ConfigError(f"cannot reach the Ray cluster at {address!r} ({e.strerror or e}): start it with "
                           "`ray start --head` (README, 'Scaling out on Ray') or fix the address") from None


def runtime_env():
    """Ray runtime environment that ships the `core` package to every worker, so the nodes
    need only the pinned dependencies (mujoco, torch, numpy, ray), not a copy of the project."""
    return {"py_modules": [os.path.dirname(os.path.abspath(__file__))],
            "env_vars": {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}}


def actor_options(cpus=1):
    """Sampling actors: CPUs reserved; a lost one is not restarted by Ray (the sampler replaces
    it itself, with the shard's state of the start of the iteration)."""
    return {"num_cpus": int(cpus), "max_restarts": 0}


def task_options(cpus=1, retries=2):
    """Stateless tasks (a crowd character): CPUs reserved; Ray re-runs one whose worker died."""
    return {"num_cpus": int(cpus), "max_retries": int(retries)}
