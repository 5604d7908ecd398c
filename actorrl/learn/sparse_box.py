"""Sparse EVI for box confidence sets (the ``bernstein`` learner): the non-zeros only.

An empirical-Bernstein box gives every next state of a pair that has no sample the same
interval ``[0, upper0]`` (its ``p_hat`` is 0, so its width depends on ``N(s, a)`` only).
:func:`sparse_box_iteration` keeps the bounds of the pair's visited next states (a
:func:`~actorrl.learn.sparse.support`) and that one ``upper0`` per pair, and runs the
greedy inner maximisation of :mod:`actorrl.learn.box` over them: the lower bounds of the
support, then the remaining mass along the states ranked by value until it is spent.
An iteration costs O(S log S + S A + nnz + the states the mass reaches) instead of
O(S^2 A).

It computes *exactly* what the dense ``optimistic_iteration(BOX, ...)`` computes, bit for
bit: the dense sums add ``0 * u = +0`` and subtract a lower bound of ``0`` for every
unvisited next state, which changes no float (``u >= 0``), and the greedy walk visits the
same states in the same order with the same widths (``upper0 - 0 = upper0``).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from actorrl.learn.evi import _improves, _shift_and_converged


@nb.njit(cache=True)
def sparse_box_iteration(
    indptr: np.ndarray,
    next_states: np.ndarray,
    lower_nz: np.ndarray,
    upper_nz: np.ndarray,
    upper0: np.ndarray,
    r_tilde: np.ndarray,
    eps: float,
    max_iter: int,
) -> tuple[np.ndarray, int, np.ndarray]:
    """``(policy, iterations, u)`` of EVI over the boxes given by their non-zeros.

    Pair ``i = s A + a`` has bounds ``lower_nz[j], upper_nz[j]`` on ``next_states[j]``
    for ``j`` in ``indptr[i]:indptr[i + 1]`` (next states increasing) and ``[0,
    upper0[s, a]]`` on every other state. ``iterations`` is negative when the cap
    stopped the loop. The pair's maximisation is written out in the loop (a helper taking
    the arrays costs numba reference counting, see :mod:`actorrl.learn.sparse`).
    """
    n_states, n_actions = r_tilde.shape
    slot = np.full(n_states, -1, dtype=np.int64)  # scratch: a pair's entry by state
    u = np.zeros(n_states)
    u_next = np.empty(n_states)
    policy = np.zeros(n_states, dtype=np.int64)
    for it in range(1, max_iter + 1):
        order = np.argsort(-u, kind="mergesort")  # the dense loop's stable ranking
        for s in range(n_states):
            best_value = 0.0
            best_action = 0
            for a in range(n_actions):
                i = s * n_actions + a
                lo = indptr[i]
                hi = indptr[i + 1]
                value = 0.0
                remaining = 1.0
                for j in range(lo, hi):  # increasing next state: the dense order
                    value += lower_nz[j] * u[next_states[j]]
                    remaining -= lower_nz[j]
                    slot[next_states[j]] = j
                width0 = upper0[s, a]
                k = 0
                while remaining > 0.0 and k < n_states:
                    state = order[k]
                    j = slot[state]
                    width = width0 if j < 0 else upper_nz[j] - lower_nz[j]
                    add = min(width, remaining)
                    value += add * u[state]
                    remaining -= add
                    k += 1
                for j in range(lo, hi):
                    slot[next_states[j]] = -1
                q = r_tilde[s, a] + value
                if a == 0 or _improves(q, best_value):
                    best_value = q
                    best_action = a
            u_next[s] = best_value
            policy[s] = best_action
        if _shift_and_converged(u, u_next, eps):
            return policy, it, u
    return policy, -max_iter, u
