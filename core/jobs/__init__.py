"""Training jobs: a directory that a worker process trains in and the add-on polls.

    run_training(env_factory, ppo_config, budget, job_dir, resume=False, job_config=None,
                 on_iteration=None, stop_flag=None) -> TrainResult       (run.py)
    Budget(samples=None, minutes=None, iterations=None)                   (budget.py)
    read_status / write_status / pid_alive, states QUEUED..FAILED         (status.py)
    read_progress(job_dir) -> [record, ...]                               (progress.py)
    load_checkpoint(job_dir), save_policy, load_policy(job_dir) -> InferencePolicy (checkpoint.py)

Directory layout (files.py): status.json, progress.jsonl, checkpoint.pt + checkpoint.json,
policy.pt + policy.json. The job's own config file is written by whoever launches it.
"""
from .budget import Budget
from .checkpoint import load_checkpoint, load_policy, policy_file, save_policy
from .progress import read_progress
from .run import TrainResult, run_training
from .signals import StopFlag
from .status import CANCELLED, DONE, FAILED, QUEUED, RUNNING, pid_alive, read_status, write_status

__all__ = ["Budget", "CANCELLED", "DONE", "FAILED", "QUEUED", "RUNNING", "StopFlag", "TrainResult",
           "load_checkpoint", "load_policy", "pid_alive", "policy_file", "read_progress", "read_status",
           "run_training", "save_policy", "write_status"]
