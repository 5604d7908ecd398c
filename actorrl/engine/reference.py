"""The reference engine: M equal-speed agents in compiled lock-step.

At simulated time ``t = 1, 2, ..., T`` agents ``0..M-1`` make their ``t``-th step in
order, in a compiled kernel that returns whenever an epoch ends; the run's learner then
synchronises (:mod:`actorrl.learn.registry`) and the kernel goes on. dist-UCRL (and
UCRL2, its M = 1 case) and the periodic baseline end an epoch after the whole step ``t``
(the instant pause of equal speeds); mod-UCRL2's server checks after every single
agent-step, so later agents of the same ``t`` already use the new policy.
No epoch starts after the final step. Every draw comes from the counter-based streams
of :mod:`actorrl.kernels.rng`, so this engine is the oracle that the others must equal.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from actorrl.kernels.rng import agent_key, key_of_step
from actorrl.kernels.step import draw_index, initial_state, sampling_table, step_table
from actorrl.learn.pooled import PooledCounts
from actorrl.learn.registry import Learner
from actorrl.learn.rules import (
    ALGORITHM_RULES,
    DIST_UCRL,
    DOUBLING,
    PERIODIC,
    dist_ucrl_triggers,
    doubling_triggers,
    periodic_triggers,
)
from actorrl.result import SimulationResult, checkpoint_times, policy_dtype

SYNC_REQUEST, PAUSE, COUNTS, POLICY, OBSERVATION, ACTION = range(6)
MESSAGE_KINDS = ("sync_request", "pause", "counts", "policy", "observation", "action")


@nb.njit(cache=True)
def run_until_sync(
    offsets: np.ndarray,
    next_states: np.ndarray,
    cdf: np.ndarray,
    mean_rewards: np.ndarray,
    bernoulli: bool,
    gain: float,
    horizon: int,
    rule: int,
    period: int,
    checkpoints: np.ndarray,
    policy: np.ndarray,
    position: np.ndarray,
    counts: np.ndarray,
    positions: np.ndarray,
    visits: np.ndarray,
    reward_sums: np.ndarray,
    epoch_start: np.ndarray,
    agent_epoch: np.ndarray,
    visited: np.ndarray,
    epoch: np.ndarray,
    states: np.ndarray,
    keys: np.ndarray,
    totals: np.ndarray,
    regret: np.ndarray,
    pseudo: np.ndarray,
    triggers: np.ndarray,
    messages: np.ndarray,
) -> bool:
    """Run lock-step from ``position`` until an epoch ends (True) or the horizon (False).

    ``position = [t, next agent, next checkpoint, samples, sync time]``: the next
    agent-step is agent ``position[1]``'s ``position[0]``-th; ``totals = [realized (M),
    expected (M)]``; ``keys`` are the agents' :func:`~actorrl.kernels.rng.agent_key`;
    ``counts``, ``positions`` and ``visits`` are a
    :class:`~actorrl.learn.pooled.PooledCounts`' arrays, kept up to date step by step.
    ``agent_epoch[i, s, a]`` counts agent ``i``'s visits in the epoch; ``visited`` lists
    the cells it made non-zero (``visited[0]`` of them, flat indices from ``visited[1]``)
    so that the end of an epoch resets those only, not all ``M S A``.
    When it returns True the epoch's bookkeeping is done (``N_k``
    updated, the epoch's counts reset) and the caller synchronises at time ``position[4]``
    after ``position[3]`` samples, then calls again with the new policy.
    """
    agents = states.shape[0]
    n_states, n_actions = visits.shape
    t0 = position[0]
    first = position[1]
    c = position[2]
    total = position[3]
    last_sample = agents * horizon
    n_check = checkpoints.shape[0]
    for t in range(t0, horizon + 1):
        requests = 0
        for i in range(first, agents):
            s = states[i]
            a = policy[s]
            j, r = draw_index(offsets, cdf, mean_rewards, bernoulli,
                              key_of_step(keys[i], t), s, a)
            s_next = next_states[j]
            counts[s, a, s_next] += 1
            positions[j] += 1
            visits[s, a] += 1
            reward_sums[s, a] += r
            totals[0, i] += r
            totals[1, i] += mean_rewards[s, a]
            states[i] = s_next
            total += 1
            if rule == DIST_UCRL:
                agent_epoch[i, s, a] += 1
                nu = agent_epoch[i, s, a]
                if nu == 1:
                    visited[0] += 1
                    visited[visited[0]] = (i * n_states + s) * n_actions + a
                if t < horizon and dist_ucrl_triggers(nu, epoch_start[s, a], agents):
                    requests += 1
                    triggers[i] += 1
            elif rule == DOUBLING:
                messages[OBSERVATION] += 1
                messages[ACTION] += 1
                epoch[s, a] += 1
                if total < last_sample and doubling_triggers(epoch[s, a], epoch_start[s, a]):
                    triggers[i] += 1
                    epoch_start += epoch
                    epoch[:] = 0
                    if i + 1 < agents:  # later agents of step t use the new policy
                        return _save(position, t, i + 1, c, total, t)
                    c = _record(checkpoints, c, t, gain, totals, regret, pseudo)
                    return _save(position, t + 1, 0, c, total, t)
        first = 0
        c = _record(checkpoints, c, t, gain, totals, regret, pseudo)
        sync = requests > 0 or (rule == PERIODIC and t < horizon and periodic_triggers(t, period))
        if sync:
            messages[SYNC_REQUEST] += requests
            if rule == DIST_UCRL:
                messages[PAUSE] += agents
            messages[COUNTS] += agents
            messages[POLICY] += agents
            epoch_start[:] = visits
            flat = agent_epoch.reshape(-1)
            for k in range(1, visited[0] + 1):
                flat[visited[k]] = 0
            visited[0] = 0
            return _save(position, t + 1, 0, c, total, t)
    _save(position, horizon + 1, 0, n_check, total, 0)
    return False


@nb.njit(cache=True, inline="always")
def _save(position, t, agent, checkpoint, total, sync_time) -> bool:
    """Store where the run stands (see :func:`run_until_sync`); True: an epoch ended."""
    position[0] = t
    position[1] = agent
    position[2] = checkpoint
    position[3] = total
    position[4] = sync_time
    return True


@nb.njit(cache=True, inline="always")
def _record(checkpoints, c, t, gain, totals, regret, pseudo) -> int:
    """Record the checkpoints at step ``t``; returns the next checkpoint's index."""
    while c < checkpoints.shape[0] and checkpoints[c] == t:
        for i in range(regret.shape[0]):
            regret[i, c] = gain * t - totals[0, i]
            pseudo[i, c] = gain * t - totals[1, i]
        c += 1
    return c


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
    learner: Learner,
    learner_params: dict[str, float],
) -> SimulationResult:
    """Run the compiled lock-step kernel, synchronising with ``learner`` between its
    segments, and wrap its arrays (arguments already validated).

    With unit speeds the steps completed by simulated time ``horizon`` are its whole part.
    """
    times_checked = checkpoint_times(horizon, n_checkpoints)
    checkpoints = np.floor(times_checked).astype(np.int64)  # steps done by each time
    steps_total = int(horizon)
    rule = ALGORITHM_RULES[algorithm]
    offsets, next_states, cdf = step_table(mdp.transitions)
    mean_rewards = np.ascontiguousarray(mdp.rewards, dtype=np.float64)
    initial_cdf = sampling_table(mdp.initial)
    s, a = mdp.n_states, mdp.n_actions
    pool = PooledCounts(offsets, next_states, s, a)
    epoch_start = np.zeros((s, a), dtype=np.int64)
    agent_epoch = np.zeros((agents if rule == DIST_UCRL else 0, s, a), dtype=np.int64)
    visited = np.zeros(agent_epoch.size + 1, dtype=np.int64)
    epoch = np.zeros((s, a), dtype=np.int64)
    states = np.array([initial_state(initial_cdf, seed, i) for i in range(agents)],
                      dtype=np.int64)
    keys = np.array([agent_key(seed, i) for i in range(agents)], dtype=np.uint64)
    totals = np.zeros((2, agents))
    regret = np.empty((agents, len(checkpoints)))
    pseudo = np.empty((agents, len(checkpoints)))
    triggers = np.zeros(agents, dtype=np.int64)
    messages = np.zeros(len(MESSAGE_KINDS), dtype=np.int64)
    position = np.array([1, 0, 0, 0, 0], dtype=np.int64)
    policies: list[np.ndarray] = []
    times: list[float] = []
    samples: list[int] = []
    iterations: list[int] = []
    stored = policy_dtype(a)

    def sync(time: int, total: int) -> np.ndarray:
        pool.total = total
        policy, evi = learner.run(pool.transitions, pool.reward_sums, agents, total, seed,
                                  len(policies), max_evi_iterations, learner_params,
                                  counts=pool)
        policies.append(policy.astype(stored))
        times.append(float(time))
        samples.append(total)
        iterations.append(evi)
        return policy

    policy = sync(0, 0)
    if rule != DOUBLING:
        messages[POLICY] += agents
    while run_until_sync(offsets, next_states, cdf, mean_rewards,
                         not mdp.deterministic_rewards, gain, steps_total, rule, period,
                         checkpoints, policy, position, pool.transitions, pool.positions,
                         pool.visits, pool.reward_sums, epoch_start, agent_epoch, visited, epoch,
                         states, keys, totals, regret, pseudo, triggers, messages):
        policy = sync(int(position[4]), int(position[3]))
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
        sync_times=np.array(times),
        sync_samples=np.array(samples, dtype=np.int64),
        policies=np.array(policies, dtype=stored).reshape(-1, s),
        steps=np.full(agents, steps_total, dtype=np.int64),
        triggers=triggers,
        evi_iterations=np.array(iterations, dtype=np.int64),
        messages={kind: int(n) for kind, n in zip(MESSAGE_KINDS, messages, strict=True) if n},
        speeds=np.ones(agents),
        learner=learner.name,
        learner_params=dict(learner_params),
    )
