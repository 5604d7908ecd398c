"""Compiled chunks of one agent's steps, and cutting them back, for the actor runtime.

An agent runs *tentative* steps (optimistic run-ahead): until a simulated time, or right
after a triggering step, or until its undo buffer is full. Each step goes straight into
the agent's sample counts (kept by entry of the step table: see :func:`take_positions`)
and regret records, as in the reference
engine; the undo buffer keeps only the position (state, time) before every
``stride``-th tentative step, a *mark*. When the coordinator decides the cut,
:func:`cut_back` re-walks the steps from the last mark before it and undoes those after
it (re-drawing their outcomes and durations, which are pure functions of
``(seed, agent, step)``), so that they are re-drawn identically later. A stride of 16
makes the buffer 16 times smaller than a step's record at the cost of re-walking at
most 15 steps a cut; a stride of 1 keeps every step's start state (and, in the next
mark, its completion time), which mod-UCRL2's server reads.

Times are in the run's ticks (:class:`~actorrl.runtime.clock.TimeGrid`): with constant
durations every step takes ``step_ticks``, an integer, so completion times are exact
integers and every comparison with them is exact; random durations are float64 sums.

Mutable scalars travel in two small arrays (few arguments keep numba's dispatch cheap):
``ints = [state, step, agent, seed, duration_kind, n_buffered]`` and
``floats = [time, speed, sigma, buffer_start_time, step_ticks]`` — ``state``/``step``/
``time`` are those after the last step taken. ``progress = [next checkpoint, steps, realized reward,
expected reward]``; checkpoint ``c`` is recorded when the first step completing after it
is taken (or by :func:`finish_checkpoints`).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from actorrl.kernels.rng import agent_key, key_of_step
from actorrl.kernels.step import CONSTANT, draw_index, duration_of_key, step_duration

STATE, STEP, AGENT, SEED, KIND, BUFFERED = range(6)
TIME, SPEED, SIGMA, BUFFER_START, STEP_TICKS = range(5)
N_INTS, N_FLOATS = 6, 5

STRIDE = 16
"""The undo buffer's default stride: a mark before every 16th tentative step."""

REACHED = 0
"""No further step completes by the requested time (or the horizon)."""
TRIGGERED = 1
"""The last step triggered a sync request."""
FULL = 2
"""The undo buffer is full: grow it and call again."""


@nb.njit(cache=True, inline="always")
def duration(kind: int, step_ticks: float, speed: float, sigma: float, seed: int, agent: int,
             step: int) -> float:
    """Agent ``agent``'s ``step``-th step in ticks: ``step_ticks`` for constant durations
    (exact), else its random draw."""
    if kind == CONSTANT:
        return step_ticks
    return step_duration(kind, speed, sigma, seed, agent, step)


@nb.njit(cache=True, inline="always")
def _duration(kind: int, step_ticks: float, speed: float, sigma: float, key) -> float:
    """:func:`duration` of the step whose key is ``key``."""
    if kind == CONSTANT:
        return step_ticks
    return duration_of_key(kind, speed, sigma, key)


@nb.njit(cache=True)
def run_chunk(
    offsets: np.ndarray,
    next_states: np.ndarray,
    cdf: np.ndarray,
    mean_rewards: np.ndarray,
    bernoulli: bool,
    policy: np.ndarray,
    epoch_start: np.ndarray,
    epoch_visits: np.ndarray,
    visited: np.ndarray,
    trigger_scale: int,
    trigger_share: int,
    ints: np.ndarray,
    floats: np.ndarray,
    until: float,
    final: float,
    stride: int,
    mark_states: np.ndarray,
    mark_times: np.ndarray,
    transitions: np.ndarray,
    reward_sums: np.ndarray,
    touched: np.ndarray,
    gain: float,
    checkpoints: np.ndarray,
    progress: np.ndarray,
    regret: np.ndarray,
    pseudo_regret: np.ndarray,
) -> int:
    """Take tentative steps completing at times ``<= until``; returns the stop reason.

    Buffered steps completed by ``final`` (no cut can come before it) first leave the
    undo buffer (those before the last mark at or before ``final``). A step triggers
    when ``epoch_visits[s, a] * trigger_scale >= max(1, N_k(s, a)) * trigger_share``
    for the pair it visited (dist-UCRL: scale ``M``, share 1; a scale of
    0 never triggers); integers, so the comparison is exact. ``epoch_visits`` counts the
    epoch's tentative visits in place; ``visited`` lists the pairs it made non-zero
    (``visited[0]`` of them, flat indices ``s A + a`` from ``visited[1]``), so that a
    new epoch clears those only. ``touched`` lists the step-table entries counted
    since the last upload (:func:`new_touched`).
    """
    mark = touched.shape[0] // 2 + 1  # see new_touched
    s = ints[STATE]
    n = ints[STEP]
    agent = ints[AGENT]
    seed = ints[SEED]
    kind = ints[KIND]
    k = ints[BUFFERED]
    t = floats[TIME]
    if final >= t:  # the usual case: every buffered step is final
        k = 0
        floats[BUFFER_START] = t
    elif k:
        marks = (k + stride - 1) // stride
        done = np.searchsorted(mark_times[:marks], final, side="right") - 1
        if done > 0:  # keep the marks from the last final one, which a cut may undo
            for m in range(done, marks):
                mark_states[m - done] = mark_states[m]
                mark_times[m - done] = mark_times[m]
            k -= done * stride
            floats[BUFFER_START] = mark_times[0]
    speed = floats[SPEED]
    sigma = floats[SIGMA]
    tick = floats[STEP_TICKS]
    c = int(progress[0])
    steps = progress[1]
    realized = progress[2]
    expected = progress[3]
    n_check = checkpoints.shape[0]
    n_actions = epoch_visits.shape[1]
    capacity = mark_states.shape[0] * stride
    due = (stride - k % stride) % stride  # steps before the next mark (0: this one)
    status = REACHED
    key0 = agent_key(seed, agent)
    next_check = checkpoints[c] if c < n_check else np.inf  # one comparison a step
    while True:
        if k == capacity:
            status = FULL
            break
        key = key_of_step(key0, n + 1)
        completion = t + _duration(kind, tick, speed, sigma, key)
        if completion > until:
            break
        if completion > next_check:  # checkpoints passed: record them
            while c < n_check and checkpoints[c] < completion:
                regret[c] = gain * steps - realized
                pseudo_regret[c] = gain * steps - expected
                c += 1
            next_check = checkpoints[c] if c < n_check else np.inf
        if due == 0:  # the position before every stride-th buffered step
            mark_states[k // stride] = s
            mark_times[k // stride] = t
            due = stride
        due -= 1
        n += 1
        t = completion
        a = policy[s]
        j, r = draw_index(offsets, cdf, mean_rewards, bernoulli, key, s, a)
        s_next = next_states[j]
        k += 1
        if touched[mark + j] == 0:  # first sample of entry j since the upload
            touched[mark + j] = s * n_actions + a + 1  # its pair, plus one
            touched[0] += 1
            touched[touched[0]] = j
        transitions[j] += 1
        reward_sums[s, a] += r
        steps += 1.0
        realized += r
        expected += mean_rewards[s, a]
        epoch_visits[s, a] += 1
        if epoch_visits[s, a] == 1:
            visited[0] += 1
            visited[visited[0]] = s * n_actions + a
        triggers = trigger_scale > 0 and (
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
    progress[0] = c
    progress[1] = steps
    progress[2] = realized
    progress[3] = expected
    return status


@nb.njit(cache=True)
def cut_back(
    offsets: np.ndarray,
    next_states: np.ndarray,
    cdf: np.ndarray,
    mean_rewards: np.ndarray,
    bernoulli: bool,
    policy: np.ndarray,
    ints: np.ndarray,
    floats: np.ndarray,
    until: float,
    stride: int,
    mark_states: np.ndarray,
    mark_times: np.ndarray,
    transitions: np.ndarray,
    reward_sums: np.ndarray,
    checkpoints: np.ndarray,
    progress: np.ndarray,
) -> int:
    """Keep the buffered steps completed by ``until``, undo the rest, empty the buffer.

    The steps from the last mark at or before ``until`` are re-drawn (their outcomes
    and durations are pure functions of their step numbers): those completed by
    ``until`` are kept, the others' samples and rewards taken back. Returns how many
    buffered steps were kept; the position becomes the cut's.
    """
    buffered = ints[BUFFERED]
    keep = buffered
    if buffered and floats[TIME] > until:
        agent = ints[AGENT]
        seed = ints[SEED]
        kind = ints[KIND]
        speed = floats[SPEED]
        sigma = floats[SIGMA]
        tick = floats[STEP_TICKS]
        first = ints[STEP] - buffered + 1  # the step number of buffered step 0
        key0 = agent_key(seed, agent)
        marks = (buffered + stride - 1) // stride
        m = max(0, int(np.searchsorted(mark_times[:marks], until, side="right")) - 1)
        s = mark_states[m]
        t = mark_times[m]
        keep = m * stride
        while keep < buffered:  # re-walk the kept steps after the mark
            key = key_of_step(key0, first + keep)
            completion = t + _duration(kind, tick, speed, sigma, key)
            if completion > until:
                break
            j, _ = draw_index(offsets, cdf, mean_rewards, bernoulli, key, s, policy[s])
            s = next_states[j]
            t = completion
            keep += 1
        ints[STATE] = s
        ints[STEP] = first - 1 + keep
        floats[TIME] = t
        for k in range(keep, buffered):  # take the undone steps back
            a = policy[s]
            j, r = draw_index(offsets, cdf, mean_rewards, bernoulli,
                              key_of_step(key0, first + k), s, a)
            transitions[j] -= 1
            reward_sums[s, a] -= r
            progress[1] -= 1.0
            progress[2] -= r
            progress[3] -= mean_rewards[s, a]
            s = next_states[j]
        # checkpoints recorded by undone steps are recorded again when re-run
        progress[0] = np.searchsorted(checkpoints, floats[TIME], side="left")
    ints[BUFFERED] = 0
    floats[BUFFER_START] = floats[TIME]
    return keep


def new_touched(entries: int) -> np.ndarray:
    """An empty list of touched step-table entries for a table of ``entries`` entries:
    ``touched[0]`` is the list's length ``m``, ``touched[1 : m + 1]`` the entries in the
    order of their first sample, and ``touched[entries + 1 + j]`` is non-zero while entry
    ``j`` is listed (so it is listed once): one plus the pair ``s A + a`` that owns it."""
    return np.zeros(2 * entries + 1, dtype=np.int64)


@nb.njit(cache=True)
def take_touched(next_states: np.ndarray, counts: np.ndarray, reward_sums: np.ndarray,
                 touched: np.ndarray):
    """:func:`take_positions` over the entries listed in ``touched`` only, in O(m log m)
    for ``m`` touched entries: the same rows, pairs, sums and total, and the same reset
    (of the touched entries and their pairs, the only non-zero ones), the list emptied."""
    m = touched[0]
    mark = touched.shape[0] // 2 + 1
    entries = touched[1:m + 1]
    entries.sort()  # in place: pair-major, next states increasing
    owners = np.empty(m, dtype=np.int64)  # the pair of each entry, as it was listed
    n_rows = 0
    n_pairs = 0
    last_pair = -1
    for q in range(m):
        j = entries[q]
        pair = touched[mark + j] - 1
        owners[q] = pair
        if counts[j]:
            n_rows += 1
            if pair != last_pair:
                n_pairs += 1
                last_pair = pair
    rows = np.empty((n_rows, 4), dtype=np.int64)
    pairs = np.empty((n_pairs, 2), dtype=np.int64)
    sums = np.empty(n_pairs)
    n_actions = reward_sums.shape[1]
    k = 0
    p = 0
    total = 0
    last_pair = -1
    for q in range(m):
        j = entries[q]
        pair = owners[q]
        s = pair // n_actions
        a = pair % n_actions
        count = counts[j]
        if count:
            total += count
            rows[k, 0] = s
            rows[k, 1] = a
            rows[k, 2] = next_states[j]
            rows[k, 3] = count
            k += 1
            if pair != last_pair:
                pairs[p, 0] = s
                pairs[p, 1] = a
                sums[p] = reward_sums[s, a]
                p += 1
                last_pair = pair
        counts[j] = 0
        touched[mark + j] = 0
    for q in range(m):  # after the sums are read: a pair may own several entries
        reward_sums[owners[q] // n_actions, owners[q] % n_actions] = 0.0
    touched[0] = 0
    return rows, pairs, sums, total


@nb.njit(cache=True)
def take_sparse(transitions: np.ndarray, reward_sums: np.ndarray):
    """Sparse ``[s, a, s_next, count]`` rows, visited ``[s, a]`` pairs, their reward sums
    and the number of samples of dense ``(S, A, S)`` counts, which are then reset to zero
    (:func:`take_positions` of a table that lists every next state of every pair)."""
    n_states, n_actions, _ = transitions.shape
    offsets = np.arange(0, n_states * n_actions * n_states + 1, n_states)
    every = np.empty(n_states * n_actions * n_states, dtype=np.int64)
    for j in range(every.shape[0]):
        every[j] = j % n_states
    return take_positions(offsets, every, transitions.reshape(-1), reward_sums)


@nb.njit(cache=True)
def take_positions(offsets: np.ndarray, next_states: np.ndarray, counts: np.ndarray,
                   reward_sums: np.ndarray):
    """An agent's upload from its counts kept by :func:`~actorrl.kernels.step.step_table`
    entry (``counts[j]`` counts moves to ``next_states[j]``): sparse ``[s, a, s_next,
    count]`` rows, visited ``[s, a]`` pairs, their reward sums and the number of
    samples, in O(S A + the table's entries); the counts and reward sums are then reset
    to zero."""
    n_states, n_actions = reward_sums.shape
    n_rows = 0
    n_pairs = 0
    for i in range(n_states * n_actions):
        visited = False
        for j in range(offsets[i], offsets[i + 1]):
            if counts[j]:
                n_rows += 1
                visited = True
        n_pairs += visited
    rows = np.empty((n_rows, 4), dtype=np.int64)
    pairs = np.empty((n_pairs, 2), dtype=np.int64)
    sums = np.empty(n_pairs)
    k = 0
    p = 0
    total = 0
    for s in range(n_states):
        for a in range(n_actions):
            i = s * n_actions + a
            visited = False
            for j in range(offsets[i], offsets[i + 1]):  # next states in increasing order
                count = counts[j]
                if count:
                    total += count
                    rows[k, 0] = s
                    rows[k, 1] = a
                    rows[k, 2] = next_states[j]
                    rows[k, 3] = count
                    counts[j] = 0
                    k += 1
                    visited = True
            if visited:
                pairs[p, 0] = s
                pairs[p, 1] = a
                sums[p] = reward_sums[s, a]
                p += 1
            reward_sums[s, a] = 0.0
    return rows, pairs, sums, total


@nb.njit(cache=True)
def cut_and_take(
    offsets: np.ndarray,
    next_states: np.ndarray,
    cdf: np.ndarray,
    mean_rewards: np.ndarray,
    bernoulli: bool,
    policy: np.ndarray,
    ints: np.ndarray,
    floats: np.ndarray,
    until: float,
    stride: int,
    mark_states: np.ndarray,
    mark_times: np.ndarray,
    transitions: np.ndarray,
    reward_sums: np.ndarray,
    checkpoints: np.ndarray,
    progress: np.ndarray,
    touched: np.ndarray,
):
    """:func:`cut_back` at ``until``, then :func:`take_touched` (an agent's pause, in
    one call); returns how many buffered steps were kept and the sparse upload."""
    buffered = ints[BUFFERED]
    keep = 0
    if buffered:
        keep = cut_back(offsets, next_states, cdf, mean_rewards, bernoulli, policy, ints,
                        floats, until, stride, mark_states, mark_times, transitions,
                        reward_sums, checkpoints, progress)
    rows, pairs, sums, total = take_touched(next_states, transitions, reward_sums, touched)
    return buffered, keep, rows, pairs, sums, total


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
