"""Exact planning on a known tabular MDP: optimal gain, bias, policy and diameter.

* :func:`solve` runs relative value iteration (RVI) on the aperiodicity transform
  ``P' = tau P + (1 - tau) I`` (same optimal gain and policies, any period becomes 1).
  It stops when ``span(u_{n+1} - u_n) < tol``; then ``min <= rho* <= max`` of that
  difference. The gain returned is then the greedy policy's gain solved exactly from its
  Poisson equation (machine precision) when that agrees within ``tol``, else the RVI
  midpoint (within ``tol / 2`` of ``rho*``).
* The bias ``h`` solves the optimality equation ``rho* + h(s) = max_a r(s,a) + P h``
  (up to the RVI error), normalised so that ``min h = 0``; ``span(h) = max h``.
* The policy is greedy for ``h``: in each state the lowest action index whose value
  ``r + P h`` is within ``10 tol`` of the best (so numerically tied actions, e.g.
  symmetric moves, resolve to the lowest index).
* :func:`diameter` is exact: for every target it solves the stochastic shortest path
  "minimise the expected time to reach the target" by policy iteration with exact linear
  solves, started from a proper policy built by breadth-first search.

Limits: the learning theory, and this module's guarantees, assume a *communicating*
MDP (:func:`is_communicating`). RVI also converges for weakly communicating MDPs and for
multichain MDPs whose optimal gain is the same from every state; if the optimal gain
depends on the start state it cannot converge and raises :class:`ConvergenceError`
after ``max_iter`` iterations. Nothing here fails silently.

The functions accept any object with ``transitions`` (S, A, S) and ``rewards`` (S, A)
arrays, typically an :class:`actorrl.envs.TabularMDP`. They run on one BLAS thread
(:mod:`actorrl.blas`: ``ACTORRL_BLAS_THREADS`` changes it), which keeps them fast on a
busy machine.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from typing import TYPE_CHECKING, NamedTuple

import numba as nb
import numpy as np

from actorrl.blas import single_threaded

if TYPE_CHECKING:
    from actorrl.envs.mdp import TabularMDP

__all__ = [
    "ConvergenceError",
    "Solution",
    "diameter",
    "hitting_times",
    "is_communicating",
    "optimal_bias",
    "optimal_gain",
    "optimal_policy",
    "require_communicating",
    "solve",
]

#: Default iteration cap of relative value iteration.
MAX_ITER = 100_000


class ConvergenceError(RuntimeError):
    """An iterative solver hit its iteration cap before meeting its tolerance."""


class Solution(NamedTuple):
    """The result of :func:`solve`."""

    gain: float
    """Optimal average reward ``rho*`` (exact when the greedy policy's Poisson equation
    agrees with RVI within ``tol``, else within ``tol / 2``)."""
    bias: np.ndarray
    """``(S,)`` bias, a solution of the optimality equation with ``min = 0``."""
    policy: np.ndarray
    """``(S,)`` int64 gain-optimal deterministic policy (ties to the lowest action)."""
    iterations: int
    """RVI iterations used."""


def _arrays(mdp: TabularMDP) -> tuple[np.ndarray, np.ndarray]:
    p = np.asarray(mdp.transitions, dtype=np.float64)
    r = np.asarray(mdp.rewards, dtype=np.float64)
    if p.ndim != 3 or p.shape[0] != p.shape[2] or r.shape != p.shape[:2]:
        raise ValueError(
            f"expected transitions (S, A, S) and rewards (S, A), got shapes {p.shape} and "
            f"{r.shape}: build the MDP with actorrl.envs.from_arrays(P, r)"
        )
    return p, r


@single_threaded
def solve(
    mdp: TabularMDP, tol: float = 1e-10, *, tau: float = 0.5, max_iter: int = MAX_ITER
) -> Solution:
    """Optimal gain, bias and policy by RVI on the aperiodicity transform with ``tau``.

    Raises :class:`ConvergenceError` if ``span(u_{n+1} - u_n) >= tol`` after
    ``max_iter`` iterations. The last few solutions are kept, by the MDP's contents: a
    sweep's runs of one MDP solve it once.
    """
    if not tol > 0:
        raise ValueError(f"tol = {tol!r} must be positive")
    if not 0.0 < tau <= 1.0:
        raise ValueError(f"tau = {tau!r} must lie in (0, 1]")
    p, r = _arrays(mdp)
    digest = hashlib.blake2b(p.tobytes(), digest_size=16)
    digest.update(r.tobytes())
    key = (digest.digest(), p.shape, float(tol), float(tau), int(max_iter))
    if key in _SOLVED:
        _SOLVED.move_to_end(key)
        return _SOLVED[key]
    solution = _relative_value_iteration(mdp, p, r, tol, tau, max_iter)
    _SOLVED[key] = solution
    if len(_SOLVED) > SOLVED_KEPT:
        _SOLVED.popitem(last=False)
    return solution


SOLVED_KEPT = 16
"""How many solutions :func:`solve` keeps (least recently used first out)."""
_SOLVED: OrderedDict[tuple, Solution] = OrderedDict()


def _relative_value_iteration(mdp: TabularMDP, p: np.ndarray, r: np.ndarray, tol: float,
                              tau: float, max_iter: int) -> Solution:
    """:func:`solve`'s work on the MDP's arrays ``p`` and ``r``."""
    n_states, n_actions = r.shape
    flat = p.reshape(n_states * n_actions, n_states)
    u = np.zeros(n_states)
    span = np.inf
    diff = np.zeros(n_states)
    iterations = 0
    while iterations < max_iter:
        iterations += 1
        q = r + tau * (flat @ u).reshape(n_states, n_actions)
        q += (1.0 - tau) * u[:, None]
        new = q.max(axis=1)
        diff = new - u
        span = diff.max() - diff.min()
        u = new - new.min()
        if span < tol:
            break
    else:
        hint = ""
        if not is_communicating(mdp):
            hint = (
                " The MDP is not communicating, so its optimal gain may depend on the start "
                "state (see require_communicating)."
            )
        raise ConvergenceError(
            f"relative value iteration did not converge within max_iter={max_iter} "
            f"iterations (span of the last difference {span:.3g} >= tol={tol:g}).{hint} "
            "Raise max_iter or tol."
        )
    gain = 0.5 * float(diff.max() + diff.min())
    bias = tau * u
    values = r + (flat @ bias).reshape(n_states, n_actions)
    tie = values >= values.max(axis=1, keepdims=True) - 10.0 * tol
    policy = np.argmax(tie, axis=1).astype(np.int64)
    exact = _policy_gain(p, r, policy)
    if exact is not None and abs(exact - gain) <= tol:
        gain = exact  # the greedy policy's gain solved exactly: rho* to machine precision
    bias.flags.writeable = False
    policy.flags.writeable = False
    return Solution(gain, bias, policy, iterations)


def _policy_gain(p: np.ndarray, r: np.ndarray, policy: np.ndarray) -> float | None:
    """The gain of a unichain ``policy`` from its Poisson equation, or None if singular."""
    n_states = r.shape[0]
    states = np.arange(n_states)
    chain = p[states, policy]
    system = np.zeros((n_states + 1, n_states + 1))
    system[:n_states, :n_states] = np.eye(n_states) - chain
    system[:n_states, n_states] = 1.0  # (I - P) h + g 1 = r
    system[n_states, 0] = 1.0  # h[0] = 0
    rhs = np.concatenate([r[states, policy], [0.0]])
    if np.linalg.cond(system) > 1e12:
        return None
    return float(np.linalg.solve(system, rhs)[n_states])


def optimal_gain(mdp: TabularMDP, tol: float = 1e-10, *, max_iter: int = MAX_ITER) -> float:
    """The optimal average reward ``rho*``, see :func:`solve`."""
    return solve(mdp, tol, max_iter=max_iter).gain


def optimal_bias(mdp: TabularMDP, tol: float = 1e-10, *, max_iter: int = MAX_ITER) -> np.ndarray:
    """The optimal bias ``h`` normalised to ``min h = 0``, see :func:`solve`."""
    return solve(mdp, tol, max_iter=max_iter).bias


def optimal_policy(mdp: TabularMDP, tol: float = 1e-10, *, max_iter: int = MAX_ITER) -> np.ndarray:
    """A gain-optimal deterministic policy, ties to the lowest action, see :func:`solve`."""
    return solve(mdp, tol, max_iter=max_iter).policy


# --- graph structure -------------------------------------------------------------------


def _adjacency(p: np.ndarray) -> np.ndarray:
    """``adj[s, s']``: some action moves ``s`` to ``s'`` with positive probability."""
    return np.any(p > 0, axis=1)


def _reachable(adj: np.ndarray, start: int) -> np.ndarray:
    """Boolean mask of the states reachable from ``start`` (itself included)."""
    seen = np.zeros(adj.shape[0], dtype=bool)
    seen[start] = True
    frontier = seen.copy()
    while frontier.any():
        frontier = np.any(adj[frontier], axis=0) & ~seen
        seen |= frontier
    return seen


def _distances_to(adj: np.ndarray, target: int) -> np.ndarray:
    """Fewest transitions from each state to ``target`` (``-1`` if unreachable)."""
    dist = np.full(adj.shape[0], -1)
    dist[target] = 0
    frontier = dist == 0
    level = 0
    while frontier.any():
        level += 1
        frontier = np.any(adj[:, frontier], axis=1) & (dist < 0)
        dist[frontier] = level
    return dist


def _proper_region(p: np.ndarray, target: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The states that can reach ``target`` with probability 1, and how.

    The region is the largest set of states that can reach the target using only actions
    that never leave it. Returns ``(dist, allowed, support)``: ``dist[s]`` is the number of
    steps to the target along allowed actions (``-1`` outside the region), ``allowed[s, a]``
    says that action ``a`` stays in the region, and ``support`` is ``p > 0``.
    """
    support = p > 0
    good = np.ones(p.shape[0], dtype=bool)
    while True:
        allowed = ~np.any(support & ~good[None, None, :], axis=2)  # (S, A)
        allowed[target] = True
        adj = np.any(support & allowed[:, :, None], axis=1)
        dist = _distances_to(adj, target)
        now = dist >= 0
        if (now == good).all():
            return dist, allowed, support
        good = now


def is_communicating(mdp: TabularMDP) -> bool:
    """Whether every state can reach every other under some policy (support of ``P > 0``)."""
    p, _ = _arrays(mdp)
    adj = _adjacency(p)
    return bool(_reachable(adj, 0).all() and _reachable(adj.T, 0).all())


def require_communicating(mdp: TabularMDP) -> None:
    """Raise ValueError naming two states that cannot reach each other, if any."""
    p, _ = _arrays(mdp)
    adj = _adjacency(p)
    names = getattr(mdp, "state_names", None) or tuple(str(s) for s in range(p.shape[0]))
    for source, graph in ((0, adj), (0, adj.T)):
        seen = _reachable(graph, source)
        if not seen.all():
            other = np.flatnonzero(~seen)
            frm, to = (source, other[0]) if graph is adj else (other[0], source)
            unreachable = np.flatnonzero(~_reachable(adj, frm))
            raise ValueError(
                f"the MDP is not communicating: state {frm} ({names[frm]!r}) cannot reach "
                f"state {to} ({names[to]!r}) under any policy; from state {frm} the states "
                f"{unreachable.tolist()} are unreachable. The regret guarantees and a finite "
                "diameter need every state to reach every other: add transitions with "
                "positive probability that connect them, or drop the unreachable states"
            )


# --- diameter ----------------------------------------------------------------------------


@single_threaded
def hitting_times(mdp: TabularMDP, target: int, *, max_iter: int | None = None) -> np.ndarray:
    """``T[s] = min_pi E[steps to reach target from s]`` (``T[target] = 0``, inf if never).

    Policy iteration on the stochastic shortest path with exact linear solves, started
    from the greedy policy of a few sweeps of value iteration over the laws' non-zeros
    when that policy is proper (exact for a deterministic MDP: policy iteration then only
    confirms it), else from a proper policy (each state takes an action that can move it
    one step closer to the target in the support graph); deterministic stationary
    policies are optimal.
    """
    p, _ = _arrays(mdp)
    n_states, n_actions = p.shape[:2]
    if not 0 <= target < n_states:
        raise ValueError(f"target = {target!r} must be a state index in 0..{n_states - 1}")
    dist, allowed, support = _proper_region(p, target)
    times = np.full(n_states, np.inf)
    times[target] = 0.0
    live = np.flatnonzero(dist > 0)  # the other states that reach the target a.s.
    if live.size == 0:
        return times
    # Proper initial policy: an allowed action that may move one step closer.
    closer = dist[None, None, :] == (dist[live] - 1)[:, None, None]
    progress = (support[live] & closer).any(axis=2) & allowed[live]
    policy = np.argmax(progress, axis=1)
    warm = _value_iteration_policy(p, target, allowed, live, n_states)
    if warm is not None:
        policy = warm
    laws = p.reshape(n_states * n_actions, n_states)  # no copy of the (S, A, S) laws
    forbidden = ~allowed[live]  # actions that may leave the region cost infinity
    eye = np.eye(live.size)
    ones = np.ones(live.size)
    rows = np.arange(live.size)
    full = np.zeros(n_states)  # the policy's times; 0 at the target and (unused) outside
    cap = max_iter if max_iter is not None else 10 * n_states * n_actions + 100
    for _ in range(cap):
        chosen = p[live, policy]  # (L, S): the policy's laws
        t = np.linalg.solve(eye - chosen[:, live], ones)
        full[live] = t
        q = 1.0 + (laws @ full).reshape(n_states, n_actions)[live]  # (L, A)
        q[forbidden] = np.inf
        best = q.min(axis=1)
        improve = q[rows, policy] - best > 1e-12 * np.maximum(1.0, best)
        if not improve.any():
            times[live] = t
            return times
        policy = np.where(improve, np.argmin(q, axis=1), policy)
    raise ConvergenceError(
        f"policy iteration for the hitting times of state {target} did not converge within "
        f"{cap} iterations; pass a larger max_iter"
    )


def _value_iteration_policy(p: np.ndarray, target: int, allowed: np.ndarray,
                            live: np.ndarray, n_states: int) -> np.ndarray | None:
    """The greedy policy (over ``live``, allowed actions only) of value iteration on the
    expected steps to ``target``, run over the laws' non-zeros for at most ``2 S`` sweeps;
    None unless that policy is proper (reaches the target from every live state)."""
    s, a, s_next = np.nonzero(p)
    n_actions = p.shape[1]
    offsets = np.zeros(n_states * n_actions + 1, dtype=np.int64)
    np.add.at(offsets, s * n_actions + a + 1, 1)
    offsets = np.cumsum(offsets)
    policy = _ssp_sweeps(offsets, s_next.astype(np.int64), p[s, a, s_next], allowed,
                         target, 2 * n_states)
    chosen = policy[live]
    moves = (a == policy[s]) & (s != target)  # the policy's moves, reversed below
    graph = np.zeros((n_states, n_states), dtype=bool)
    graph[s_next[moves], s[moves]] = True
    reached = _reachable(graph, target)  # the states the policy takes to the target, w.p. 1
    # (a finite chain reaches its absorbing target almost surely from every state that
    # reaches it with positive probability)
    return chosen if reached[live].all() else None


STABLE_SWEEPS = 16
"""Value iteration stops once its greedy policy has not changed for this many sweeps
(policy iteration then confirms or improves it)."""


@nb.njit(cache=True)
def _ssp_sweeps(offsets, next_states, probabilities, allowed, target, sweeps):
    """Jacobi value iteration ``T(s) = 1 + min_a sum_j p_j T(s_j)`` from ``T = 0``
    (``T(target) = 0``) over allowed actions, until no value moves by more than 1e-9 of
    its size, the greedy policy (ties to the lowest action) has not changed for
    ``STABLE_SWEEPS`` sweeps, or ``sweeps``; that policy."""
    n_states, n_actions = allowed.shape
    times = np.zeros(n_states)
    new = np.zeros(n_states)
    policy = np.zeros(n_states, dtype=np.int64)
    stable = 0
    for _ in range(sweeps):
        moved = False
        switched = False
        for s in range(n_states):
            if s == target:
                continue
            best = np.inf
            choice = 0
            for a in range(n_actions):
                if not allowed[s, a]:
                    continue
                i = s * n_actions + a
                q = 1.0
                for j in range(offsets[i], offsets[i + 1]):
                    q += probabilities[j] * times[next_states[j]]
                if q < best:
                    best = q
                    choice = a
            switched |= choice != policy[s]
            policy[s] = choice
            new[s] = best
            moved |= abs(best - times[s]) > 1e-9 * best
        times, new = new, times
        stable = 0 if switched else stable + 1
        if not moved or stable >= STABLE_SWEEPS:
            break
    return policy


@single_threaded
def diameter(mdp: TabularMDP) -> float:
    """``D = max_{s != s'} min_pi E[time to reach s' from s]``; inf if not communicating.

    Exact up to floating-point rounding (one stochastic shortest path per target).
    A single-state MDP has diameter 0. Cost: per target a sparse value iteration and
    one or a few dense linear solves of size S - milliseconds for the paper's MDPs,
    about 3 s for S = 400 (Taxi).
    """
    p, _ = _arrays(mdp)
    if not is_communicating(mdp):
        return float("inf")
    worst = 0.0
    for target in range(p.shape[0]):
        worst = max(worst, float(hitting_times(mdp, target).max()))
    return worst
