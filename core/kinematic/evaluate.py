"""Forecast evaluation of Sec. 6.2 / Table 1: MAE and FAE over the 2 s horizon.

Metrics (DESIGN.md): in joint-angle space = the humanoid's hinge angles (radians, all
non-root hinges; root position and orientation are not part of it). Per window and
forecast sample, d_k = || q_hat_k - q_k ||_2 over the hinges for each future frame k;
MAE = mean_k d_k, FAE = d_f (the last frame, 2 s ahead). A stochastic method's figures
are the mean over n_samples (10) samples, then the mean over windows. APD (diversity of the
samples, not in the paper's table) shows whether a CVAE's samples differ at all.

A method is any callable (the hook for the physics-based dual policy, later)

    forecast(past_feats (B, p, D), past_qpos (B, p, nq), n_samples, seed) -> (S, B, f, n_hinges) radians

    es = eval_set(data, clip_indices, past, future, stride)
    row = evaluate_method("CVAE", kinematic_method(fc), es, n_samples=10)   # {"mae", "fae", ...}
    print(format_table([row, ...], info))
"""
import functools
import os

import numpy as np

from .dataset import Windows
from .poses import HINGES_START


def angle_difference(a, b):
    """a - b for angles in radians, wrapped to [-pi, pi): a simulated hinge that has turned past
    pi (qpos 3.2) is 0.08 rad from a pose feature of -3.08, not 6.2."""
    return np.mod(np.asarray(a, np.float64) - np.asarray(b, np.float64) + np.pi, 2 * np.pi) - np.pi


def angle_errors(pred, true):
    """pred (S, B, f, n), true (B, f, n) hinge angles -> (mae (B,), fae (B,)), means over the S samples.
    Per frame the error is the L2 norm over hinges of the wrapped angle differences."""
    d = np.linalg.norm(angle_difference(pred, np.asarray(true)[None]), axis=-1)  # (S, B, f)
    return d.mean(axis=2).mean(axis=0), d[:, :, -1].mean(axis=0)


def diversity(pred):
    """Mean over windows, frames and sample pairs of || q_hat_i - q_hat_j ||_2 (the APD of
    forecasting papers); pred (S, B, f, n) -> float, 0.0 for a single sample."""
    pred = np.asarray(pred, np.float64)
    s = pred.shape[0]
    if s < 2:
        return 0.0
    d = np.linalg.norm(angle_difference(pred[:, None], pred[None]), axis=-1)  # (S, S, B, f)
    return float(d.sum(axis=(0, 1)).mean() / (s * (s - 1)))


def eval_set(data, clip_indices, past, future, stride=10):
    """Held-out windows: {"past_feats" (B, p, D), "past_qpos" (B, p, nq), "future_hinges" (B, f, n),
    "clips" [names], "windows" B}. Windows start every `stride` frames of each clip."""
    w = Windows.from_clips(data, clip_indices, past, future, stride)
    feats = w.gather(np.arange(len(w)))
    qpos = np.stack([data.qpos[c][o:o + past] for c, o in zip(w.clip, w.offset)])
    layout = data.layout
    return {"past_feats": feats[:, :past], "past_qpos": qpos, "future_hinges": feats[:, past:, layout.hinges],
            "clips": sorted({data.names[c] for c in w.clip}), "windows": len(w), "skipped_short": w.skipped,
            "stride": stride, "past": past, "future": future}


def zero_velocity(past_feats, past_qpos, n_samples=1, seed=0, future=60):
    """The zero-velocity forecast: the last past frame's hinge angles held for `future` frames -> (1, B, f, n)."""
    last = np.asarray(past_qpos)[:, -1, HINGES_START:]
    return np.repeat(last[None, :, None], future, axis=2)


def kinematic_method(forecaster):
    """A trained core.kinematic Forecaster as an evaluation method (hinge angles of its forecast features)."""
    hinges = forecaster.layout.hinges

    def forecast(past_feats, past_qpos, n_samples, seed):
        return forecaster(past_feats, n_samples, seed)[..., hinges]
    return forecast


def evaluate_method(name, forecast, es, n_samples=10, seed=0, physics_based=False, stochastic=None, **extra):
    """Run `forecast` on eval set `es` -> a table row {"method", "physics_based", "mae", "fae", "samples", ...}."""
    pred = np.asarray(forecast(es["past_feats"], es["past_qpos"], n_samples, seed))
    want = (es["windows"], es["future"], es["future_hinges"].shape[-1])
    if pred.ndim != 4 or pred.shape[1:] != want:
        raise ValueError(f"{name}: forecast has shape {pred.shape}, expected (samples, {', '.join(map(str, want))})")
    mae, fae = angle_errors(pred, es["future_hinges"])
    return {"method": name, "physics_based": bool(physics_based), "mae": float(mae.mean()), "fae": float(fae.mean()),
            "samples": int(pred.shape[0]), "diversity": diversity(pred), "stochastic": bool(pred.shape[0] > 1 if stochastic is None else stochastic),
            **extra}


def format_table(rows, info):
    """Table 1 of the paper, on our data: method, physics-based, MAE, FAE, and the training budget."""
    lines = [f"Forecast over {info['future']} frames ({info['future'] / info['fps']:.1f} s) from {info['past']} past frames, "
             f"{info['fps']:.0f} Hz; joint-angle space ({info['n_hinges']} hinges, rad)",
             f"data: {info['data']}",
             f"split: {info['split']}",
             f"eval: {info['windows']} windows (every {info['stride']} frames) of {info['eval_clips']} held-out clips; "
             f"stochastic methods: mean of {info['samples']} samples",
             "",
             f"{'method':<24} {'physics':>7} {'MAE':>8} {'FAE':>8} {'APD':>7}   budget"]
    for r in rows:
        budget = r.get("budget") or "-"
        lines.append(f"{r['method']:<24} {'yes' if r['physics_based'] else 'no':>7} {r['mae']:8.3f} {r['fae']:8.3f} {r.get('diversity', 0.0):7.3f}   {budget}")
    return "\n".join(lines)


def compare(models, data, samples=10, stride=10, seed=0, dropped=(), physics=()):
    """Table 1 rows for trained models [(job_dir, Forecaster)] plus the zero-velocity baseline,
    on all clips of `data` (held-out clips, checked by the caller) -> (rows, info).
    physics: [(name, forecast, extra)] physics-based methods (the dual policy and its Table 2
    ablations), evaluated on the same windows."""
    first = models[0][1].meta
    paths = data.paths
    es = eval_set(data, list(range(len(paths))), models[0][1].past, models[0][1].future, stride)
    fc0 = models[0][1]
    rows = []
    for d, fc in models:
        m = fc.meta
        budget = f"{m['iteration']} it, {m['windows']} windows, {m['elapsed_s'] / 60:.1f} min"
        rows.append(evaluate_method(fc.name.upper() if fc.name != "aclstm" else "acLSTM", kinematic_method(fc), es,
                                    samples, seed, stochastic=fc.stochastic, job_dir=os.path.abspath(str(d)),
                                    budget=budget, iterations=m["iteration"], windows_seen=m["windows"],
                                    train_s=m["elapsed_s"], train_clips=len(m["train_clips"])))
    for name, forecast, extra in physics:
        rows.append(evaluate_method(name, forecast, es, samples, seed, physics_based=True, stochastic=True, **extra))
    rows.append(evaluate_method("Zero-velocity", functools.partial(zero_velocity, future=fc0.future), es, 1,
                                seed, stochastic=False, budget="-"))
    jd = first["job"]["data"]
    info = {"past": fc0.past, "future": fc0.future, "fps": jd["fps"], "n_hinges": first["n_hinges"],
            "data": f"{len(first['train_clips']) + len(first['test_clips'])} clips in "
                    f"{', '.join(sorted({os.path.dirname(p) for p in jd['clips']}))}",
            "split": f"{len(first['train_clips'])} train / {len(first['test_clips'])} test clips by clip, "
                     + (f"held out by name ({', '.join(jd['test_clips'])})" if jd.get("test_clips") else
                        f"per motion kind (test_fraction {jd['test_fraction']}, split_seed {jd['split_seed']})")
                     + (f"; {len(dropped)} given clips dropped as training clips" if dropped else ""),
            "windows": es["windows"], "stride": es["stride"], "eval_clips": len(es["clips"]),
            "samples": samples, "eval_clip_names": es["clips"], "skipped_short": es["skipped_short"]}
    return rows, info
