"""The dual-policy model as a forecaster, for Table 1/2: from a held-out second of motion,
the humanoid starts at its last frame, the kinematic policy forecasts from that past and
the control policy tracks the forecast in MuJoCo for 2 s; the *simulated* joint angles are
the forecast. A humanoid that falls keeps its last pose for the rest of the window."""

import numpy as np

BATCH = 32


def dual_label(job):
    """Row name of a dual-policy job in the tables (the Table 2 ablations by their settings)."""
    if job.env.residual_mode == "off":
        return "Dual-policy w/o RF"
    if job.env.action_base != "reference":
        return "Dual-policy w/o add. act."
    return f"Dual-policy (RFC-{job.env.residual_mode})"


def physics_forecaster(job_dir, batch=BATCH):
    """(forecast(past_feats, past_qpos, n_samples, seed) -> (S, W, f, H), job) of a train-dual job,
    with the policy synthesis plays (best.pt when the job has one, else policy.pt)."""
    from ..jobs import load_policy, policy_file
    from .job import build_dual, make_dual_env, load_dual_job

    job = load_dual_job(job_dir)
    problem = build_dual(job)
    policy = load_policy(policy_file(job_dir)[0])
    env = make_dual_env(job, problem, num_envs=batch, segments=1, num_threads=job.env.num_threads, init_noise=0.0)
    policy.check_fits(env, job_dir)
    env.auto_reset = False
    f, nh = env.future, env.nh

    def forecast(past_feats, past_qpos, n_samples=1, seed=0):
        past_qpos = np.asarray(past_qpos, float)
        w_total = past_qpos.shape[0]
        out = np.zeros((n_samples, w_total, f, nh))
        for s in range(n_samples):
            env.rng = np.random.default_rng(seed * 1000 + s)
            env.forecast_seed = (seed * 1000 + s) * 7919
            for lo in range(0, w_total, batch):
                idx = np.arange(lo, min(lo + batch, w_total))
                rows = np.resize(idx, batch)  # pad the last chunk with repeats
                for b, w in enumerate(rows):
                    env.start_from_past(b, past_qpos[w], noise=False)
                env._forecast(list(range(batch)))
                obs = env._observe(env._gather())
                alive = np.ones(batch, dtype=bool)
                for t in range(f):
                    obs, _, done, _ = env.step(np.asarray(policy(obs), dtype=np.float64))
                    hinges = np.array([d.qpos[7:] for d in env.datas])
                    if t and not alive.all():
                        hinges[~alive] = last[~alive]  # a fallen humanoid keeps its last pose
                    last = hinges
                    alive &= ~done
                    out[s, idx, t] = hinges[:len(idx)]
        return out

    return forecast, job
