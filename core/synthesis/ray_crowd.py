"""A crowd's syntheses as Ray tasks, spread over however many nodes the cluster has.

    for seed, run in synthesize_on_ray(job_dir, 60.0, seeds=[0, 1, 2], address="auto"):
        ...   # run: synthesize()'s dict, or the exception that task raised

The Synthesizer (humanoid, clips, forecaster, control policy) is loaded here once and put in
the object store, so the worker nodes need the pinned dependencies but not the job folder;
results come back in the order they finish and are written by the caller (the bake stays
in Blender, the files in the job's own folder). A task whose worker dies is retried by Ray
(max_retries), on another node if its own is gone.
"""
from ..ray_cluster import connect, task_options
from .synthesize import load_synthesizer, synthesize

TASK_RETRIES = 2


def _play(synthesizer, seconds, seed):
    import torch

    torch.set_num_threads(1)  # one CPU per task, as reserved
    return synthesize(synthesizer, seconds, seed)


def synthesize_on_ray(job_dir, seconds, seeds, address=None, cpus_per_task=1):
    """Yield (seed, result dict or Exception) for each seed, as the tasks finish."""
    ray = connect(address)
    synthesizer = ray.put(load_synthesizer(job_dir))
    task = ray.remote(_play).options(**task_options(cpus_per_task, TASK_RETRIES))
    pending = {task.remote(synthesizer, float(seconds), int(seed)): int(seed) for seed in seeds}
    while pending:
        ready, _ = ray.wait(list(pending), num_returns=1)
        for ref in ready:
            seed = pending.pop(ref)
            try:
                yield seed, ray.get(ref)
            except Exception as e:  # one character's failure must not lose the others
                yield seed, e
