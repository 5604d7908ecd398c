"""Sparse SYNCHRONIZE for L1 confidence sets: the pooled counts' non-zeros only.

Pooled counts of a large MDP are sparse: a pair's samples reach the few next states its
law puts mass on. :func:`support` lists each pair's visited next states (a CSR layout:
pair ``i = s A + a`` owns entries ``indptr[i]:indptr[i + 1]``, next states increasing),
and :func:`sparse_extended_value_iteration` runs EVI's L1 inner maximisation over them
plus the best-valued state, in O(S log S + S A + nnz) an iteration instead of O(S^2 A)
(times the number of states the excess mass is taken from, usually one).

It computes *exactly* what the dense :func:`~actorrl.learn.evi.extended_value_iteration`
computes, bit for bit (policies, iteration counts and values): the dense sums add
``0 * u = +0`` for every unvisited next state, which changes no float, and its removal
of the excess mass takes nothing from a state of probability 0; the sparse loop does the
same additions and removals in the same order and skips only those exact no-ops.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from actorrl.learn.evi import COVERS_SIMPLEX, _improves, _shift_and_converged


@nb.njit(cache=True)
def support(transition_counts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(indptr, next_states, counts)``: the non-zero counts of ``(S, A, S)`` counts."""
    n_states, n_actions, _ = transition_counts.shape
    nnz = 0
    for s in range(n_states):
        for a in range(n_actions):
            for s2 in range(n_states):
                nnz += transition_counts[s, a, s2] != 0
    indptr = np.empty(n_states * n_actions + 1, dtype=np.int64)
    next_states = np.empty(nnz, dtype=np.int64)
    counts = np.empty(nnz, dtype=np.int64)
    j = 0
    for s in range(n_states):
        for a in range(n_actions):
            indptr[s * n_actions + a] = j
            for s2 in range(n_states):
                count = transition_counts[s, a, s2]
                if count != 0:
                    next_states[j] = s2
                    counts[j] = count
                    j += 1
    indptr[n_states * n_actions] = j
    return indptr, next_states, counts


@nb.njit(cache=True)
def support_of_positions(offsets: np.ndarray, next_states: np.ndarray, positions: np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`support` of counts kept by :func:`~actorrl.kernels.step.step_table` entry
    (``positions[j]`` counts moves to ``next_states[j]``; pair ``i`` owns entries
    ``offsets[i]:offsets[i + 1]``, next states increasing), in O(S A + the entries)."""
    nnz = 0
    for j in range(positions.shape[0]):
        nnz += positions[j] != 0
    pairs = offsets.shape[0] - 1
    indptr = np.empty(pairs + 1, dtype=np.int64)
    columns = np.empty(nnz, dtype=np.int64)
    counts = np.empty(nnz, dtype=np.int64)
    k = 0
    for i in range(pairs):
        indptr[i] = k
        for j in range(offsets[i], offsets[i + 1]):
            if positions[j] != 0:
                columns[k] = next_states[j]
                counts[k] = positions[j]
                k += 1
    indptr[pairs] = k
    return indptr, columns, counts


@nb.njit(cache=True)
def density(transition_counts: np.ndarray) -> float:
    """The fraction of non-zero entries of ``(S, A, S)`` counts."""
    nnz = 0
    for value in transition_counts.ravel():
        nnz += value != 0
    return nnz / max(1, transition_counts.size)


@nb.njit(cache=True)
def sparse_empirical_model(indptr: np.ndarray, counts: np.ndarray, reward_sums: np.ndarray
                           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`~actorrl.learn.empirical.empirical_model` on a :func:`support`: ``(p_nz,
    r_hat, n)`` with ``p_nz`` the empirical probabilities of the non-zeros."""
    n_states, n_actions = reward_sums.shape
    p_nz = np.empty(counts.shape[0])
    r_hat = np.empty((n_states, n_actions))
    n = np.empty((n_states, n_actions))
    for i in range(n_states * n_actions):
        visits = 0
        for j in range(indptr[i], indptr[i + 1]):
            visits += counts[j]
        m = max(1, visits)
        for j in range(indptr[i], indptr[i + 1]):
            p_nz[j] = counts[j] / m
        r_hat[i // n_actions, i % n_actions] = reward_sums[i // n_actions, i % n_actions] / m
        n[i // n_actions, i % n_actions] = m
    return p_nz, r_hat, n


@nb.njit(cache=True)
def sparse_confidence_bounds(
    indptr: np.ndarray, counts: np.ndarray, reward_sums: np.ndarray, agents: int,
    total: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """:func:`~actorrl.learn.bounds.confidence_bounds` on a :func:`support`: ``(p_nz,
    r_tilde, d, eps)`` with ``p_nz`` the empirical probabilities of the non-zeros."""
    n_states, n_actions = reward_sums.shape
    t = max(1.0, total / agents)
    log_r = math.log(2.0 * agents * n_states * n_actions * t)
    log_p = math.log(2.0 * agents * n_actions * t)
    p_nz, r_tilde, n = sparse_empirical_model(indptr, counts, reward_sums)
    d = np.empty((n_states, n_actions))
    for s in range(n_states):
        for a in range(n_actions):
            r_tilde[s, a] += math.sqrt(7.0 * log_r / (2.0 * n[s, a]))
            d[s, a] = math.sqrt(14.0 * n_states * log_p / n[s, a])
    return p_nz, r_tilde, d, 1.0 / math.sqrt(agents * t)


WIDE = 16
"""A pair with more non-zeros than this takes its excess mass along the global ranking."""


@nb.njit(cache=True)
def sparse_extended_value_iteration(
    indptr: np.ndarray,
    next_states: np.ndarray,
    p_nz: np.ndarray,
    d: np.ndarray,
    r_tilde: np.ndarray,
    eps: float,
    max_iter: int,
) -> tuple[np.ndarray, int, np.ndarray]:
    """:func:`~actorrl.learn.evi.extended_value_iteration` on a :func:`support` with the
    empirical probabilities ``p_nz``: the same ``(policy, iterations, u)``.

    Each pair's inner maximisation is written out in the loop rather than called: passing
    the arrays to a helper costs numba reference counting (measured: 6x the work itself on
    Taxi's supports of one or two next states)."""
    n_states, n_actions = r_tilde.shape
    mass = np.zeros((n_states, n_actions))
    ranked = False  # as in the dense loop: sort only for a ball smaller than the simplex
    for s in range(n_states):
        for a in range(n_actions):
            i = s * n_actions + a
            for j in range(indptr[i], indptr[i + 1]):
                mass[s, a] += p_nz[j]
            ranked |= d[s, a] < COVERS_SIMPLEX
    rank = np.empty(n_states, dtype=np.int64)
    row = np.zeros(n_states)  # scratch: a wide pair's probabilities by state, left zero
    u = np.zeros(n_states)
    u_next = np.empty(n_states)
    policy = np.zeros(n_states, dtype=np.int64)
    order = np.arange(n_states)
    for it in range(1, max_iter + 1):
        if ranked:
            order = np.argsort(-u, kind="mergesort")
            for k in range(n_states):
                rank[order[k]] = k
        else:
            order[0] = np.argmax(u)
        best = order[0]
        for s in range(n_states):
            best_value = 0.0
            best_action = 0
            for a in range(n_actions):
                i = s * n_actions + a
                radius = d[s, a]
                if radius >= COVERS_SIMPLEX:  # the whole simplex, as in the dense loop
                    value = u[best]
                else:  # the dense inner maximisation over the pair's non-zeros
                    lo = indptr[i]
                    hi = indptr[i + 1]
                    value = 0.0
                    p_best = 0.0
                    for j in range(lo, hi):  # increasing next state: the dense order
                        value += p_nz[j] * u[next_states[j]]
                        if next_states[j] == best:
                            p_best = p_nz[j]
                    add = min(1.0 - p_best, 0.5 * radius)
                    value += add * u[best]
                    excess = mass[s, a] + add - 1.0
                    # the dense loop takes from the worst-ranked states first, never from
                    # the best (rank 0): along the ranking for a wide pair, else picking
                    # the pair's next states by decreasing rank, as many as needed
                    if excess > 0.0 and hi - lo > WIDE:
                        for j in range(lo, hi):
                            row[next_states[j]] = p_nz[j]
                        k = n_states - 1
                        while excess > 0.0 and k > 0:
                            state = order[k]
                            take = min(row[state], excess)
                            value -= take * u[state]
                            excess -= take
                            k -= 1
                        for j in range(lo, hi):
                            row[next_states[j]] = 0.0
                    else:
                        last = n_states
                        while excess > 0.0:
                            pick = -1
                            pick_rank = 0
                            for j in range(lo, hi):
                                r = rank[next_states[j]]
                                if pick_rank < r < last:
                                    pick = j
                                    pick_rank = r
                            if pick < 0:
                                break
                            take = min(p_nz[pick], excess)
                            value -= take * u[next_states[pick]]
                            excess -= take
                            last = pick_rank
                q = r_tilde[s, a] + value
                if a == 0 or _improves(q, best_value):
                    best_value = q
                    best_action = a
            u_next[s] = best_value
            policy[s] = best_action
        if _shift_and_converged(u, u_next, eps):
            return policy, it, u
    return policy, -max_iter, u


@nb.njit(cache=True)
def sparse_synchronize_support(indptr: np.ndarray, next_states: np.ndarray,
                               counts: np.ndarray, reward_sums: np.ndarray, agents: int,
                               total: float, max_iter: int) -> tuple[np.ndarray, int]:
    """:func:`~actorrl.learn.synchronize.synchronize` from a :func:`support`."""
    p_nz, r_tilde, d, eps = sparse_confidence_bounds(indptr, counts, reward_sums, agents,
                                                     total)
    policy, iterations, _ = sparse_extended_value_iteration(indptr, next_states, p_nz, d,
                                                            r_tilde, eps, max_iter)
    return policy, iterations


@nb.njit(cache=True)
def sparse_synchronize(transition_counts: np.ndarray, reward_sums: np.ndarray, agents: int,
                       total: float, max_iter: int) -> tuple[np.ndarray, int]:
    """:func:`~actorrl.learn.synchronize.synchronize` through the sparse path."""
    indptr, next_states, counts = support(transition_counts)
    return sparse_synchronize_support(indptr, next_states, counts, reward_sums, agents, total,
                                      max_iter)


SPARSE_MIN_STATES = 50
"""Below this many states the dense loops are faster (benchmarks/bench_sparse.py)."""
SPARSE_MAX_DENSITY = 0.25
"""Above this fraction of non-zero counts the dense loops are faster."""


def sparse_pays(pooled) -> bool:
    """Whether the sparse path is the faster for these pooled counts (it computes the
    same policy either way): enough states, and few enough non-zeros."""
    return (pooled.n_states >= SPARSE_MIN_STATES
            and pooled.density <= SPARSE_MAX_DENSITY)
