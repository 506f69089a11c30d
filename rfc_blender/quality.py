"""How good a policy is, in words: the figures of an evaluation record, for the panel and batch.

An evaluation record is a line of a job's evals.jsonl (the worker evaluates the
deterministic policy every so often while training) or its metrics.json (`core evaluate`,
what Bake plays); both use the metric names of DESIGN.md. No bpy here.
"""


def best_of(evals):
    """The best evaluation so far: the last record flagged `best` ({} when there is none).

    The worker flags an evaluation when it becomes the best so far and writes its policy
    to best.pt, so the last flagged one is the policy Bake plays.
    """
    return next((e for e in reversed(evals) if e.get("best")), {})


def clock(seconds):
    """Training time as M:SS (or H:MM:SS)."""
    s = int(round(seconds or 0))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"


def outcome(rec):
    """'success', 'fell at frame F' or 'off the motion from frame F' (more than 0.3 m of mean
    joint error: core.evaluate's success), what a user first wants to know."""
    if rec.get("success"):
        return "success"
    if rec.get("fall_frame") is not None:
        return f"fell at frame {rec['fall_frame']}"
    if rec.get("off_track_frame") is not None:
        return f"off the motion from frame {rec['off_track_frame']}"
    return "no success"


def body_weight_pct(rec):
    """Mean residual force as a percentage of body weight, or None."""
    ratio = rec.get("residual_force_body_weight_ratio")
    return None if ratio is None else 100.0 * ratio


def short(rec):
    """One phrase for a job's summary line: 'eval: success, 85 mm'."""
    mm = rec.get("mpjpe_mm")
    return f"eval: {outcome(rec)}" + (f", {mm:.0f} mm" if mm is not None else "")


def mpjpe_figures(rec):
    """'85 mm world, 40 mm root-relative' (root-relative only when the record has it)."""
    text = f"{rec['mpjpe_mm']:.0f} mm world" if rec.get("mpjpe_mm") is not None else "-"
    if rec.get("mpjpe_root_mm") is not None:
        text += f", {rec['mpjpe_root_mm']:.0f} mm root-relative"
    return text


def force_figures(rec):
    """'12% of body weight (95 N)': the mean residual force."""
    pct = body_weight_pct(rec)
    if pct is None:
        return "-"
    newtons = rec.get("residual_force_mean_n")
    return f"{pct:.0f}% of body weight" + (f" ({newtons:.0f} N)" if newtons is not None else "")


def when(rec):
    """'at 2:00 (iteration 40)': where in training an evaluation was made."""
    bits = []
    if rec.get("wall_s") is not None:
        bits.append(f"at {clock(rec['wall_s'])}")
    if rec.get("iteration") is not None:
        bits.append(f"(iteration {rec['iteration']})")
    return " ".join(bits)


def readout(evals):
    """[(text, icon)] for the Train RFC panel: the latest evaluation's figures, then which is the best.

    Icons are Blender icon names; an empty list of evaluations gives one waiting line.
    """
    if not evals:
        return [("Quality: waiting for the first evaluation", "TIME")]
    last, best = evals[-1], best_of(evals)
    lines = [(f"Latest eval {when(last)}: {outcome(last)}", "CHECKMARK" if last.get("success") else "ERROR"),
             (f"MPJPE {mpjpe_figures(last)}", "BLANK1"), (f"Residual force {force_figures(last)}", "BLANK1")]
    if best is last:
        lines.append(("This is the best so far: Bake plays it", "SOLO_ON"))
    elif best:
        lines.append((f"Best so far {when(best)}: {outcome(best)}, {mpjpe_figures(best)}", "SOLO_ON"))
    else:
        lines.append(("No best policy yet: Bake plays the latest one", "INFO"))
    return lines


def report(metrics):
    """The figures of a metrics.json as printed lines (the end of `make demo`, batch `report`)."""
    which = ""
    if metrics.get("policy"):  # which policy evaluate played (core evaluate --policy best|last)
        it = metrics.get("policy_iteration")
        which = f" (the {metrics['policy']} policy" + (f", iteration {it})" if it is not None else ")")
    lines = [f"result:          {outcome(metrics)}{which}", f"MPJPE:           {mpjpe_figures(metrics)}",
             f"residual force:  {force_figures(metrics)}"]
    if metrics.get("residual_force_peak_n") is not None:
        lines[-1] += f", peak {metrics['residual_force_peak_n']:.0f} N"
    if metrics.get("foot_skating_m_s") is not None:
        ref = metrics.get("ref_foot_skating_m_s")
        lines.append(f"foot skating:    {metrics['foot_skating_m_s']:.2f} m/s"
                     + (f" (the reference's own: {ref:.2f} m/s)" if ref is not None else ""))
    if metrics.get("foot_slip_m_s") is not None:  # where the feet touch: a pivot on the ball of the foot is no slip
        ref = metrics.get("ref_foot_slip_m_s")
        lines.append(f"foot slip:       {metrics['foot_slip_m_s']:.2f} m/s where a foot touches the floor"
                     + (f" (the reference's own: {ref:.2f} m/s)" if ref is not None else ""))
    if metrics.get("ground_penetration_mm") is not None:
        ref = metrics.get("ref_ground_penetration_mm")
        lines.append(f"penetration:     {metrics['ground_penetration_mm']:.0f} mm into the floor at most"
                     + (f" (the reference's own: {ref:.0f} mm)" if ref is not None else ""))
    return lines
