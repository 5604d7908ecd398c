"""Compiled chunks of one agent's steps, and committing them, for the actor runtime.

An agent runs *tentative* steps into a buffer (optimistic run-ahead): until a simulated
time, or right after a triggering step, or until the buffer is full. The coordinator then
decides the cut, and :func:`commit` applies the buffered steps up to it to the agent's
sample counts and regret records; the rest are discarded, to be re-drawn identically
later (the draws are counter-based).

Mutable scalars travel in two small arrays (few arguments keep numba's dispatch cheap):
``ints = [state, step, agent, seed, duration_kind, n_buffered]`` and
``floats = [time, speed, sigma]`` — ``state``/``step``/``time`` are those after the last
buffered step. Buffer rows are ``(s, a, s_next)`` and ``(reward, completion_time)``.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from actorrl.kernels.step import draw_step, step_duration

STATE, STEP, AGENT, SEED, KIND, BUFFERED = range(6)
TIME, SPEED, SIGMA = range(3)

REACHED = 0
"""No further step completes by the requested time (or the horizon)."""
TRIGGERED = 1
"""The last buffered step triggered a sync request."""
FULL = 2
"""The buffer is full: grow it and call again."""


@nb.njit(cache=True)
def run_chunk(
    cdf: np.ndarray,
    mean_rewards: np.ndarray,
    bernoulli: bool,
    policy: np.ndarray,
    epoch_start: np.ndarray,
    epoch_visits: np.ndarray,
    trigger_scale: float,
    trigger_share: float,
    ints: np.ndarray,
    floats: np.ndarray,
    until: float,
    steps_buffer: np.ndarray,
    values_buffer: np.ndarray,
) -> int:
    """Run tentative steps completing at times ``<= until``; returns the stop reason.

    A step triggers when ``epoch_visits[s, a] * trigger_scale >= max(1, N_k(s, a)) *
    trigger_share`` for the pair it visited (dist-UCRL: scale ``M``, share 1; a scale of
    0 never triggers). ``epoch_visits`` counts the epoch's tentative visits in place.
    """
    s = ints[STATE]
    n = ints[STEP]
    agent = ints[AGENT]
    seed = ints[SEED]
    kind = ints[KIND]
    k = ints[BUFFERED]
    t = floats[TIME]
    speed = floats[SPEED]
    sigma = floats[SIGMA]
    capacity = steps_buffer.shape[0]
    status = REACHED
    while True:
        if k == capacity:
            status = FULL
            break
        completion = t + step_duration(kind, speed, sigma, seed, agent, n + 1)
        if completion > until:
            break
        n += 1
        t = completion
        a = policy[s]
        s_next, r = draw_step(cdf, mean_rewards, bernoulli, seed, agent, n, s, a)
        steps_buffer[k, 0] = s
        steps_buffer[k, 1] = a
        steps_buffer[k, 2] = s_next
        values_buffer[k, 0] = r
        values_buffer[k, 1] = t
        k += 1
        epoch_visits[s, a] += 1
        triggers = trigger_scale > 0.0 and (
            epoch_visits[s, a] * trigger_scale >= max(1, epoch_start[s, a]) * trigger_share
        )
        s = s_next
        if triggers:
            status = TRIGGERED
            break
    ints[STATE] = s
    ints[STEP] = n
    ints[BUFFERED] = k
    floats[TIME] = t
    return status


@nb.njit(cache=True)
def commit(
    steps_buffer: np.ndarray,
    values_buffer: np.ndarray,
    until: float,
    ints: np.ndarray,
    floats: np.ndarray,
    committed_ints: np.ndarray,
    committed_floats: np.ndarray,
    mean_rewards: np.ndarray,
    gain: float,
    transitions: np.ndarray,
    reward_sums: np.ndarray,
    checkpoints: np.ndarray,
    progress: np.ndarray,
    regret: np.ndarray,
    pseudo_regret: np.ndarray,
) -> int:
    """Keep the buffered steps completed by ``until``, drop the rest; returns how many kept.

    The kept steps go into the counts and regret records and advance the committed
    position; the tentative position is reset to it and the buffer emptied.
    ``progress = [next checkpoint index, steps, realized reward, expected reward]``; a
    checkpoint is recorded once a later step arrives (or by :func:`finish_checkpoints`).
    """
    buffered = ints[BUFFERED]
    n_keep = np.searchsorted(values_buffer[:buffered, 1], until, side="right")
    if n_keep > 0:
        committed_ints[STATE] = steps_buffer[n_keep - 1, 2]
        committed_ints[STEP] += n_keep
        committed_floats[TIME] = values_buffer[n_keep - 1, 1]
    ints[:] = committed_ints
    floats[:] = committed_floats
    c = int(progress[0])
    steps = progress[1]
    realized = progress[2]
    expected = progress[3]
    n_check = checkpoints.shape[0]
    for k in range(n_keep):
        completion = values_buffer[k, 1]
        while c < n_check and checkpoints[c] < completion:
            regret[c] = gain * steps - realized
            pseudo_regret[c] = gain * steps - expected
            c += 1
        s = steps_buffer[k, 0]
        a = steps_buffer[k, 1]
        transitions[s, a, steps_buffer[k, 2]] += 1
        r = values_buffer[k, 0]
        reward_sums[s, a] += r
        steps += 1.0
        realized += r
        expected += mean_rewards[s, a]
    progress[0] = c
    progress[1] = steps
    progress[2] = realized
    progress[3] = expected
    return n_keep


@nb.njit(cache=True)
def take_sparse(transitions: np.ndarray, reward_sums: np.ndarray):
    """Sparse ``[s, a, s_next, count]`` rows, visited ``[s, a]`` pairs and their reward
    sums of the counts so far, which are then reset to zero (an agent's upload)."""
    n_states, n_actions, _ = transitions.shape
    n_rows = 0
    n_pairs = 0
    for s in range(n_states):
        for a in range(n_actions):
            visited = False
            for s2 in range(n_states):
                if transitions[s, a, s2]:
                    n_rows += 1
                    visited = True
            n_pairs += visited
    rows = np.empty((n_rows, 4), dtype=np.int64)
    pairs = np.empty((n_pairs, 2), dtype=np.int64)
    sums = np.empty(n_pairs)
    i = 0
    j = 0
    for s in range(n_states):
        for a in range(n_actions):
            visited = False
            for s2 in range(n_states):
                count = transitions[s, a, s2]
                if count:
                    rows[i, 0] = s
                    rows[i, 1] = a
                    rows[i, 2] = s2
                    rows[i, 3] = count
                    transitions[s, a, s2] = 0
                    i += 1
                    visited = True
            if visited:
                pairs[j, 0] = s
                pairs[j, 1] = a
                sums[j] = reward_sums[s, a]
                j += 1
            reward_sums[s, a] = 0.0
    return rows, pairs, sums


@nb.njit(cache=True)
def finish_checkpoints(
    gain: float, checkpoints: np.ndarray, progress: np.ndarray, regret: np.ndarray,
    pseudo_regret: np.ndarray,
) -> None:
    """Record every checkpoint not yet recorded with the final totals (end of the run)."""
    for c in range(int(progress[0]), checkpoints.shape[0]):
        regret[c] = gain * progress[1] - progress[2]
        pseudo_regret[c] = gain * progress[1] - progress[3]
    progress[0] = checkpoints.shape[0]
