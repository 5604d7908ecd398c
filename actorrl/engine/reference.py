"""The reference engine: M equal-speed agents in compiled lock-step.

At simulated time ``t = 1, 2, ..., T`` agents ``0..M-1`` make their ``t``-th step in
order. dist-UCRL (and UCRL2, its M = 1 case) and the periodic baseline end an epoch after
the whole step ``t`` (the instant pause of equal speeds); mod-UCRL2's server checks after
every single agent-step, so later agents of the same ``t`` already use the new policy.
No epoch starts after the final step. Every draw comes from the counter-based streams
of :mod:`actorrl.kernels.rng`, so this engine is the oracle that the others must equal.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from actorrl.kernels.step import draw_step, initial_state, sampling_table
from actorrl.learn.rules import (
    ALGORITHM_RULES,
    DIST_UCRL,
    DOUBLING,
    PERIODIC,
    dist_ucrl_triggers,
    doubling_triggers,
    periodic_triggers,
)
from actorrl.learn.synchronize import synchronize
from actorrl.result import SimulationResult, checkpoint_times

SYNC_REQUEST, PAUSE, COUNTS, POLICY, OBSERVATION, ACTION = range(6)
MESSAGE_KINDS = ("sync_request", "pause", "counts", "policy", "observation", "action")


@nb.njit(cache=True)
def _log_sync(policies, times, samples, iterations, k, policy, t, total, evi_iterations):
    """Record sync ``k`` (growing the log arrays when full); returns the arrays."""
    if k == times.shape[0]:
        cap = 2 * k
        grown_p = np.empty((cap, policies.shape[1]), dtype=np.int64)
        grown_t = np.empty(cap)
        grown_n = np.empty(cap, dtype=np.int64)
        grown_i = np.empty(cap, dtype=np.int64)
        grown_p[:k] = policies
        grown_t[:k] = times
        grown_n[:k] = samples
        grown_i[:k] = iterations
        policies, times, samples, iterations = grown_p, grown_t, grown_n, grown_i
    policies[k] = policy
    times[k] = t
    samples[k] = total
    iterations[k] = evi_iterations
    return policies, times, samples, iterations


@nb.njit(cache=True)
def run_lockstep(
    cdf: np.ndarray,
    mean_rewards: np.ndarray,
    bernoulli: bool,
    initial_cdf: np.ndarray,
    gain: float,
    agents: int,
    horizon: int,
    seed: int,
    rule: int,
    period: int,
    checkpoints: np.ndarray,
    max_iter: int,
):
    """Run one simulation; returns the raw arrays that :func:`simulate_reference` wraps."""
    n_states, n_actions = mean_rewards.shape
    counts = np.zeros((n_states, n_actions, n_states), dtype=np.int64)
    reward_sums = np.zeros((n_states, n_actions))
    epoch_start = np.zeros((n_states, n_actions), dtype=np.int64)
    agent_epoch = np.zeros((agents, n_states, n_actions), dtype=np.int64)
    epoch = np.zeros((n_states, n_actions), dtype=np.int64)
    states = np.empty(agents, dtype=np.int64)
    for i in range(agents):
        states[i] = initial_state(initial_cdf, seed, i)
    realized = np.zeros(agents)
    expected = np.zeros(agents)
    n_check = checkpoints.shape[0]
    regret = np.empty((agents, n_check))
    pseudo = np.empty((agents, n_check))
    triggers = np.zeros(agents, dtype=np.int64)
    messages = np.zeros(6, dtype=np.int64)

    policies = np.empty((64, n_states), dtype=np.int64)
    sync_times = np.empty(64)
    sync_samples = np.empty(64, dtype=np.int64)
    evi_iterations = np.empty(64, dtype=np.int64)
    policy, iterations = synchronize(counts, reward_sums, agents, 0.0, max_iter)
    policies, sync_times, sync_samples, evi_iterations = _log_sync(
        policies, sync_times, sync_samples, evi_iterations, 0, policy, 0.0, 0, iterations)
    k = 1
    if rule != DOUBLING:
        messages[POLICY] += agents

    total = 0
    last_sample = agents * horizon
    c = 0
    for t in range(1, horizon + 1):
        requests = 0
        for i in range(agents):
            s = states[i]
            a = policy[s]
            s_next, r = draw_step(cdf, mean_rewards, bernoulli, seed, i, t, s, a)
            counts[s, a, s_next] += 1
            reward_sums[s, a] += r
            realized[i] += r
            expected[i] += mean_rewards[s, a]
            states[i] = s_next
            total += 1
            if rule == DIST_UCRL:
                agent_epoch[i, s, a] += 1
                visits = agent_epoch[i, s, a]
                if t < horizon and dist_ucrl_triggers(visits, epoch_start[s, a], agents):
                    requests += 1
                    triggers[i] += 1
            elif rule == DOUBLING:
                messages[OBSERVATION] += 1
                messages[ACTION] += 1
                epoch[s, a] += 1
                if total < last_sample and doubling_triggers(epoch[s, a], epoch_start[s, a]):
                    triggers[i] += 1
                    policy, iterations = synchronize(counts, reward_sums, agents, total, max_iter)
                    policies, sync_times, sync_samples, evi_iterations = _log_sync(
                        policies, sync_times, sync_samples, evi_iterations, k, policy, t, total,
                        iterations)
                    k += 1
                    epoch_start += epoch
                    epoch[:] = 0
        while c < n_check and checkpoints[c] == t:
            for i in range(agents):
                regret[i, c] = gain * t - realized[i]
                pseudo[i, c] = gain * t - expected[i]
            c += 1
        sync = requests > 0 or (rule == PERIODIC and t < horizon and periodic_triggers(t, period))
        if sync:
            policy, iterations = synchronize(counts, reward_sums, agents, total, max_iter)
            policies, sync_times, sync_samples, evi_iterations = _log_sync(
                policies, sync_times, sync_samples, evi_iterations, k, policy, t, total, iterations)
            k += 1
            messages[SYNC_REQUEST] += requests
            if rule == DIST_UCRL:
                messages[PAUSE] += agents
            messages[COUNTS] += agents
            messages[POLICY] += agents
            for s in range(n_states):
                for a in range(n_actions):
                    visits = 0
                    for s2 in range(n_states):
                        visits += counts[s, a, s2]
                    epoch_start[s, a] = visits
            agent_epoch[:] = 0
    return (
        regret,
        pseudo,
        policies[:k].copy(),
        sync_times[:k].copy(),
        sync_samples[:k].copy(),
        evi_iterations[:k].copy(),
        triggers,
        messages,
    )


def simulate_reference(
    mdp,
    *,
    algorithm: str,
    agents: int,
    horizon: float,
    seed: int,
    period: int,
    n_checkpoints: int,
    gain: float,
    max_evi_iterations: int,
) -> SimulationResult:
    """Run the compiled lock-step kernel and wrap its arrays (arguments already validated).

    With unit speeds the steps completed by simulated time ``horizon`` are its whole part.
    """
    times_checked = checkpoint_times(horizon, n_checkpoints)
    checkpoints = np.floor(times_checked).astype(np.int64)  # steps done by each time
    steps_total = int(horizon)
    regret, pseudo, policies, times, samples, iterations, triggers, messages = run_lockstep(
        sampling_table(mdp.transitions),
        np.ascontiguousarray(mdp.rewards, dtype=np.float64),
        not mdp.deterministic_rewards,
        sampling_table(mdp.initial),
        gain,
        agents,
        steps_total,
        seed,
        ALGORITHM_RULES[algorithm],
        period,
        checkpoints,
        max_evi_iterations,
    )
    steps = np.full(agents, steps_total, dtype=np.int64)
    return SimulationResult(
        algorithm=algorithm,
        engine="reference",
        mode="central",
        agents=agents,
        horizon=float(horizon),
        seed=seed,
        n_states=mdp.n_states,
        n_actions=mdp.n_actions,
        optimal_gain=gain,
        checkpoints=times_checked,
        regret=regret,
        pseudo_regret=pseudo,
        sync_times=times,
        sync_samples=samples,
        policies=policies,
        steps=steps,
        triggers=triggers,
        evi_iterations=iterations,
        messages={kind: int(n) for kind, n in zip(MESSAGE_KINDS, messages, strict=True) if n},
        speeds=np.ones(agents),
    )
