"""Extended Value Iteration (Algorithm 3), one compiled loop for every confidence set.

``optimistic_iteration(kind, ...)`` runs the outer loop; ``kind`` picks the inner
maximisation ``max_{p in C(s, a)} p . u`` over the pair's set of plausible laws:

* ``L1``: ``||p - p_hat||_1 <= d`` (Jaksch et al. 2010): put ``d / 2`` extra mass on the
  best-valued state (capped at 1) and remove the excess from the worst-valued states first;
* ``BOX``: per-entry bounds ``lower <= p <= upper`` on the simplex (:mod:`.box`);
* ``KL``: ``KL(p_hat || p) <= d`` (Filippi et al. 2010, :mod:`.klball`);
* ``VALUE``: the single law ``p_hat`` (plain value iteration: the sampled MDP of PSRL).

States are ranked by value with a stable sort (ties: lowest state index ranks higher).
Each iteration costs O(S^2 A) plus one sort (times the Newton steps for ``KL``); an L1
ball of radius 2 or more holds the whole simplex and costs O(1), and when every ball does,
no sort is needed (the best state is the lowest index of ``max u``); ``u``
is shifted so that ``min u = 0``; the loop stops when ``span(u_{i+1} - u_i) < eps``;
ties between actions go to the lowest index. Reaching ``max_iter`` is reported as a
negative iteration count. ``extended_value_iteration`` is the ``L1`` case.

Ties are judged with a relative tolerance, ``TIE_TOLERANCE``: an action replaces the
best so far only if its value is larger by more than that. Exactly tied values in exact
arithmetic (common: every unvisited pair is equally optimistic) then select the lowest
index whatever the rounding of the summation order.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from actorrl.learn.box import _box_value
from actorrl.learn.klball import _kl_value

DEFAULT_MAX_ITER = 100_000
TIE_TOLERANCE = 1e-12
COVERS_SIMPLEX = 2.0
"""An L1 ball of this radius or more around a law holds every law (the L1 diameter of the
simplex is 2): its inner maximisation is ``max u`` exactly."""


@nb.njit(cache=True, inline="always")
def _optimistic_value(
    p_row: np.ndarray, mass: float, radius: float, u: np.ndarray, order: np.ndarray
) -> float:
    """``max p . u`` over laws within L1 distance ``radius`` of ``p_row`` (O(S)).

    ``mass`` is ``p_row.sum()``: 1, or 0 for a pair without samples. A ball of radius 2
    or more holds the whole simplex: its maximum is ``u[order[0]]``, returned as is (O(1)).
    """
    n = u.shape[0]
    best = order[0]
    if radius >= COVERS_SIMPLEX:
        return u[best]
    value = 0.0
    for s in range(n):  # strict IEEE order (no fastmath): same policy on every machine
        value += p_row[s] * u[s]
    add = min(1.0 - p_row[best], 0.5 * radius)
    value += add * u[best]
    excess = mass + add - 1.0
    k = n - 1
    while excess > 0.0 and k > 0:
        j = order[k]
        take = min(p_row[j], excess)
        value -= take * u[j]
        excess -= take
        k -= 1
    return value


@nb.njit(cache=True)
def optimistic_value(p_row: np.ndarray, radius: float, u: np.ndarray) -> float:
    """The inner maximisation's value, as EVI computes it (for tests and inspection)."""
    order = np.argsort(-u, kind="mergesort")
    return _optimistic_value(p_row, p_row.sum(), radius, u, order)


@nb.njit(cache=True)
def optimistic_distribution(p_row: np.ndarray, radius: float, u: np.ndarray) -> np.ndarray:
    """The maximising law of the inner problem (for inspection and tests)."""
    n = u.shape[0]
    order = np.argsort(-u, kind="mergesort")
    p = p_row.copy()
    best = order[0]
    add = min(1.0 - p_row[best], 0.5 * radius)
    if radius >= COVERS_SIMPLEX:  # the whole simplex: all mass on the best state
        p[:] = 0.0
        p[best] = 1.0
        return p
    p[best] += add
    excess = p.sum() - 1.0
    k = n - 1
    while excess > 0.0 and k > 0:
        j = order[k]
        take = min(p[j], excess)
        p[j] -= take
        excess -= take
        k -= 1
    return p


L1 = 0
BOX = 1
KL = 2
VALUE = 3
KINDS = {"l1": L1, "box": BOX, "kl": KL, "value": VALUE}


@nb.njit(cache=True)
def extended_value_iteration(
    p_hat: np.ndarray,
    d: np.ndarray,
    r_tilde: np.ndarray,
    eps: float,
    max_iter: int = DEFAULT_MAX_ITER,
) -> tuple[np.ndarray, int, np.ndarray]:
    """``(policy, iterations, u)``: an ``eps``-optimal policy of the extended MDP (L1 sets).

    ``iterations`` is negative (``-max_iter``) when the cap stopped the loop.
    """
    none = np.empty((0, 0, 0))
    return optimistic_iteration(L1, p_hat, d, none, none, r_tilde, eps, max_iter)


@nb.njit(cache=True)
def optimistic_iteration(
    kind: int,
    p_hat: np.ndarray,
    radius: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    r_tilde: np.ndarray,
    eps: float,
    max_iter: int,
) -> tuple[np.ndarray, int, np.ndarray]:
    """``(policy, iterations, u)`` of EVI with the inner maximisation ``kind``.

    ``p_hat`` (S, A, S) and ``radius`` (S, A) serve ``L1`` and ``KL`` (``p_hat`` alone,
    ``VALUE``); ``lower`` and ``upper`` (S, A, S) serve ``BOX`` (pass empty arrays for
    what a kind does not use). ``iterations`` is negative when the cap stopped the loop.
    """
    nb.literally(kind)  # compiled once per kind: the branches below fold away
    if kind == KL:  # the laws' supports, once: KL works on them (O(support) per pair)
        indptr, cols, pv = _supports(p_hat)
    else:
        indptr, cols, pv = np.zeros(1, np.int64), np.zeros(0, np.int64), np.zeros(0)
    return _iterate(kind, p_hat, radius, lower, upper, indptr, cols, pv, r_tilde, eps,
                    max_iter)


@nb.njit(cache=True)
def kl_iteration(
    indptr: np.ndarray,
    cols: np.ndarray,
    pv: np.ndarray,
    radius: np.ndarray,
    r_tilde: np.ndarray,
    eps: float,
    max_iter: int,
) -> tuple[np.ndarray, int, np.ndarray]:
    """``optimistic_iteration(KL, ...)`` from the supports of ``p_hat``: pair ``i = s A +
    a`` has probabilities ``pv[j]`` on next states ``cols[j]`` (increasing) for ``j`` in
    ``indptr[i]:indptr[i + 1]`` (a :func:`~actorrl.learn.sparse.support` layout), without
    the dense (S, A, S) law. The same ``(policy, iterations, u)``."""
    none = np.empty((0, 0, 0))
    return _iterate(KL, none, radius, none, none, indptr, cols, pv, r_tilde, eps, max_iter)


@nb.njit(cache=True)
def _iterate(
    kind: int,
    p_hat: np.ndarray,
    radius: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    indptr: np.ndarray,
    cols: np.ndarray,
    pv: np.ndarray,
    r_tilde: np.ndarray,
    eps: float,
    max_iter: int,
) -> tuple[np.ndarray, int, np.ndarray]:
    """The loop of :func:`optimistic_iteration`; ``KL`` reads its laws from ``indptr,
    cols, pv`` (the supports), the other kinds from ``p_hat`` or ``lower, upper``."""
    nb.literally(kind)
    n_states, n_actions = r_tilde.shape
    mass = np.empty((n_states, n_actions))
    # BOX and KL rank the states by value; L1 only for a ball smaller than the simplex
    ranked = kind in (BOX, KL)
    if kind == L1:
        for s in range(n_states):
            for a in range(n_actions):
                mass[s, a] = p_hat[s, a].sum()
                ranked |= radius[s, a] < COVERS_SIMPLEX
    u = np.zeros(n_states)
    u_next = np.empty(n_states)
    policy = np.zeros(n_states, dtype=np.int64)
    order = np.arange(n_states)
    for it in range(1, max_iter + 1):
        if ranked:
            order = np.argsort(-u, kind="mergesort")
        elif kind == L1:  # only the best state counts: the sort's first, lowest index
            order[0] = np.argmax(u)
        for s in range(n_states):
            best_value = 0.0
            best_action = 0
            for a in range(n_actions):
                if kind == L1:
                    v = _optimistic_value(p_hat[s, a], mass[s, a], radius[s, a], u, order)
                elif kind == BOX:
                    v = _box_value(lower[s, a], upper[s, a], u, order)
                elif kind == KL:
                    i = s * n_actions + a
                    v = _kl_value(cols, pv, indptr[i], indptr[i + 1], radius[s, a], u, order)
                else:
                    v = _expected_value(p_hat[s, a], u)
                q = r_tilde[s, a] + v
                if a == 0 or _improves(q, best_value):
                    best_value = q
                    best_action = a
            u_next[s] = best_value
            policy[s] = best_action
        if _shift_and_converged(u, u_next, eps):
            return policy, it, u
    return policy, -max_iter, u


@nb.njit(cache=True, inline="always")
def _improves(q: float, best: float) -> bool:
    """Whether an action's value ``q`` beats the best so far by more than the tie
    tolerance (the tie rule of every EVI loop: ties keep the lower action index)."""
    return q > best + TIE_TOLERANCE * (1.0 + abs(best))


@nb.njit(cache=True, inline="always")
def _shift_and_converged(u: np.ndarray, u_next: np.ndarray, eps: float) -> bool:
    """Move ``u_next`` into ``u`` shifted so that ``min u = 0``; True once ``span(u_next -
    u) < eps`` (the stopping rule of every EVI loop, the dense and the sparse ones)."""
    lo = np.inf
    hi = -np.inf
    for s in range(u.shape[0]):
        diff = u_next[s] - u[s]
        lo = min(lo, diff)
        hi = max(hi, diff)
    shift = u_next.min()
    for s in range(u.shape[0]):
        u[s] = u_next[s] - shift
    return hi - lo < eps


@nb.njit(cache=True)
def _supports(p_hat: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The non-zeros of ``p_hat`` (S, A, S) by pair ``s * A + a``: ``(indptr, next
    states, probabilities)``, next states increasing."""
    n_states, n_actions, _ = p_hat.shape
    indptr = np.zeros(n_states * n_actions + 1, dtype=np.int64)
    for s in range(n_states):
        for a in range(n_actions):
            listed = 0
            for t in range(p_hat.shape[2]):
                listed += p_hat[s, a, t] > 0.0
            indptr[s * n_actions + a + 1] = indptr[s * n_actions + a] + listed
    cols = np.empty(indptr[-1], dtype=np.int64)
    pv = np.empty(indptr[-1])
    k = 0
    for s in range(n_states):
        for a in range(n_actions):
            for t in range(p_hat.shape[2]):
                if p_hat[s, a, t] > 0.0:
                    cols[k] = t
                    pv[k] = p_hat[s, a, t]
                    k += 1
    return indptr, cols, pv


@nb.njit(cache=True, inline="always")
def _expected_value(p_row: np.ndarray, u: np.ndarray) -> float:
    value = 0.0
    for s in range(u.shape[0]):
        value += p_row[s] * u[s]
    return value
