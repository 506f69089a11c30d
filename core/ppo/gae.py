"""Generalized Advantage Estimation (Schulman et al. 2016) with time-limit bootstrapping."""
import numpy as np


def gae(rewards, values, dones, truncated, terminal_values, last_values, gamma, lam):
    """Advantages and returns for a batch of T steps from N environments.

    Arguments (T steps, N envs; t indexes the step, whose reward is rewards[t]):
        rewards (T, N):         r_t.
        values (T, N):          V(s_t), the value of the observation the action was taken in.
        dones (T, N) bool:      the episode ended after step t (by failure *or* truncation);
                                the next row of that env starts a new episode.
        truncated (T, N) bool:  the subset of dones that ended by time limit / end of clip:
                                the state after the step still has a future, so it is
                                bootstrapped with terminal_values instead of 0.
        terminal_values (T, N): V(last obs of the episode) where truncated (other entries ignored).
        last_values (N,):       V(s_T), the observation after the last step (bootstrap for
                                episodes still running at the end of the batch).
        gamma, lam:             discount and GAE lambda.

    Returns (advantages (T, N), returns (T, N)) as float64, returns = advantages + values.

        next_value_t = terminal_values[t] if truncated[t]; 0 if failed[t];
                       values[t+1] (last_values for t = T-1) otherwise
        delta_t = r_t + gamma * next_value_t - V(s_t)
        A_t     = delta_t + gamma * lam * (1 - dones[t]) * A_{t+1}
    """
    rewards = np.asarray(rewards, dtype=np.float64)
    values = np.asarray(values, dtype=np.float64)
    dones = np.asarray(dones, dtype=bool)
    truncated = np.asarray(truncated, dtype=bool) & dones
    terminal_values = np.asarray(terminal_values, dtype=np.float64)
    T = rewards.shape[0]
    next_values = np.concatenate([values[1:], np.asarray(last_values, dtype=np.float64)[None]], 0)
    next_values = np.where(dones, np.where(truncated, terminal_values, 0.0), next_values)
    deltas = rewards + gamma * next_values - values
    carry = (gamma * lam) * (~dones)
    adv = np.zeros_like(rewards)
    running = np.zeros(rewards.shape[1:])
    for t in range(T - 1, -1, -1):
        running = deltas[t] + carry[t] * running
        adv[t] = running
    return adv, adv + values
