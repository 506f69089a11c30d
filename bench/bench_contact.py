"""Where an imitation job's foot skating comes from: the simulated feet against the reference's.

    python bench/bench_contact.py JOB_DIR [--policy best|last] [--top 8]

Plays the job's policy as `evaluate` does (its evaluation physics, from frame 0) and the
reference through the same contact test, then prints per foot:
  - the share of frames each touches the floor (simulation, reference);
  - the simulation's skating split by whether the reference's foot is down too: a sim foot
    that drags on the floor while the reference's is in the air is not what the reference's
    own skating (the target's baseline) counts;
  - the root's height against the reference's (a crouching humanoid puts its feet down where
    the reference's swing above the floor), and the reference's lowest foot per frame (a
    clip whose feet go into the floor, or hover, has no one right height);
  - the skating again as the slip of the foot's lowest corner (the same corner of its box at
    both frames of a pair): a foot that pivots on its edge, as in a pirouette, moves its body
    origin (the ankle, what the skating figure follows) without sliding where it touches;
  - the frame pairs that slide fastest.
Reads the job folder only (nothing is written). Session 17, 05_06 seed 1 (0.97 M samples):
left foot down 50 % of frames against the reference's 15 %, 68 % of the sliding (summed
speed) from pairs whose reference foot is in the air, the root 45 mm below the reference's.
"""
import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from core.evaluate import EVALUATION_ENV, evaluate_policy, pair_speeds, play_reference  # noqa: E402
from core.jobs import policy_file  # noqa: E402
from core.jobs.checkpoint import load_policy  # noqa: E402
from core.training import build_problem, make_env, read_config_file  # noqa: E402


def skating_split(sim, ref, fps):
    """Per foot: contact shares and the sim's sliding split by the reference foot's contact.
    sim, ref: play() / play_reference() records of the same frames."""
    v_sim, v_ref = pair_speeds(sim["body_pos"], fps), pair_speeds(ref["body_pos"], fps)
    rows = []
    for k, body in enumerate(sim["foot_index"]):
        sim_down, ref_down = sim["foot_contact"][:, k], ref["foot_contact"][:, k]
        sim_pairs = sim_down[1:] & sim_down[:-1]
        ref_pairs = ref_down[1:] & ref_down[:-1]
        split = {}
        for name, sel in (("ref_down", sim_pairs & ref_pairs), ("ref_up", sim_pairs & ~ref_pairs)):
            split[name] = {"pairs": int(sel.sum()), "sum_m_s": float(v_sim[sel, body].sum()),
                           "sim_m_s": float(v_sim[sel, body].mean()) if sel.any() else 0.0,
                           "ref_m_s": float(v_ref[sel, body].mean()) if sel.any() else 0.0}
        rows.append({"body": int(body), "sim_down": float(sim_down.mean()), "ref_down": float(ref_down.mean()),
                     "split": split, "pairs": sim_pairs, "speeds": v_sim[:, body], "ref_speeds": v_ref[:, body]})
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("job_dir")
    ap.add_argument("--policy", default="best", choices=["best", "last"])
    ap.add_argument("--top", type=int, default=8, help="fastest sliding frame pairs to list per foot")
    args = ap.parse_args()
    job = read_config_file(os.path.join(args.job_dir, "config.json"))
    _, humanoid, reference = build_problem(job)
    path, _ = policy_file(args.job_dir, args.policy)
    sim, metrics = evaluate_policy(job, humanoid, reference, load_policy(path), str(path))
    frames = sim["body_pos"].shape[0]
    env = make_env(job, humanoid, reference, num_envs=1, num_threads=1, **EVALUATION_ENV)
    ref = play_reference(env, reference, frames=frames)
    print(f"{path}: {frames} frames, world / root-relative MPJPE {metrics['mpjpe_mm']:.0f} / "
          f"{metrics['mpjpe_root_mm']:.0f} mm, skating {metrics['foot_skating_m_s']:.3f} m/s "
          f"(the reference's {metrics['ref_foot_skating_m_s']:.3f})")
    dz = (sim["body_pos"][:, 0, 2] - ref["body_pos"][:, 0, 2]) * 1000
    print(f"root height - the reference's, mm: mean {dz.mean():.0f}, median {np.median(dz):.0f}, "
          f"10th / 90th percentile {np.percentile(dz, 10):.0f} / {np.percentile(dz, 90):.0f}")
    low = ref["foot_height"].min(axis=1) * 1000
    print(f"the reference's lowest foot per frame, mm above the floor: 5/50/95th percentile "
          f"{np.percentile(low, 5):.0f} / {np.median(low):.0f} / {np.percentile(low, 95):.0f}; "
          f"{(low < -10).mean():.0%} of frames more than 10 mm into it, {(low > 20).mean():.0%} over 20 mm above")
    names = reference.body_names
    print(f"slip of the lowest corner of a foot that is down (core.evaluate.corner_slip): simulation "
          f"{metrics['foot_slip_m_s']:.3f} m/s, the reference {metrics['ref_foot_slip_m_s']:.3f}")
    rows = skating_split(sim, ref, reference.fps)
    total = sum(s["sum_m_s"] for row in rows for s in row["split"].values())
    for row in rows:
        print(f"{names[row['body']]}: down in {row['sim_down']:.0%} of frames (the reference's {row['ref_down']:.0%})")
        for name, s in row["split"].items():
            where = "reference foot down too" if name == "ref_down" else "reference foot in the air"
            share = s["sum_m_s"] / total if total else 0.0
            print(f"  {where:26s} {s['pairs']:4d} pairs, sim {s['sim_m_s']:.3f} m/s (reference {s['ref_m_s']:.3f}), "
                  f"{share:.0%} of all sliding")
        idx = np.flatnonzero(row["pairs"])
        fastest = sorted(idx[np.argsort(-row["speeds"][idx])[:args.top]])
        print("  fastest pairs (frame: sim / reference m/s, foot z sim / reference mm): " + ", ".join(
            f"{t}: {row['speeds'][t]:.2f} / {row['ref_speeds'][t]:.2f}, "
            f"{sim['body_pos'][t, row['body'], 2] * 1000:.0f} / {ref['body_pos'][t, row['body'], 2] * 1000:.0f}"
            for t in fastest))


if __name__ == "__main__":
    main()
