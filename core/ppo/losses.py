"""PPO losses as pure functions of tensors (B = minibatch size)."""
import torch


def clipped_surrogate(logp, old_logp, advantages, clip, behaviour_weights=None):
    """Negative clipped surrogate objective (PPO, Schulman et al. 2017, Eq. 7).

    logp, old_logp, advantages: (B,). Returns (loss scalar, stats dict of floats:
    approx_kl (the low-variance k3 estimator), clip_frac (share of clipped ratios)).
    behaviour_weights: optional (B,) pi_old / pi_behaviour of each sample, for data collected
    by an older policy than old_logp's (decoupled PPO, Hilton et al. 2021: the ratio is
    clipped around the policy the update starts from, the sample reweighted to it).
    """
    log_ratio = logp - old_logp
    ratio = torch.exp(log_ratio)
    surr1 = ratio * advantages
    surr2 = torch.clamp(ratio, 1.0 - clip, 1.0 + clip) * advantages
    surrogate = torch.min(surr1, surr2)
    loss = -(surrogate if behaviour_weights is None else behaviour_weights * surrogate).mean()
    with torch.no_grad():
        approx_kl = ((ratio - 1.0) - log_ratio).mean().item()
        clip_frac = ((ratio - 1.0).abs() > clip).float().mean().item()
    return loss, {"approx_kl": approx_kl, "clip_frac": clip_frac}


def value_loss(pred, returns):
    """Mean squared error between V(s) predictions (B,) and return targets (B,)."""
    return (pred - returns).pow(2).mean()
