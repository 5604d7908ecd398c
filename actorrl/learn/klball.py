"""The inner maximisation over a KL ball: ``max q . u`` for ``KL(p || q) <= eps``.

Filippi, Cappé and Garivier (2010), "Optimism in reinforcement learning and
Kullback-Leibler divergence", Appendix (maximisation of a linear function on a KL ball).
With ``S+`` the support of ``p``, ``Z`` the other states and, for ``nu > max_{S+} u``,
the tilted law ``q_nu(i) = (p_i / (nu - u_i)) / sum_j p_j / (nu - u_j)`` on ``S+``::

    f(nu) = KL(p || q_nu) = sum_i p_i log(nu - u_i) + log sum_i p_i / (nu - u_i)

decreases from +inf to 0. The maximiser is:

* if the best value over all states is taken only in ``Z`` (``u_Z = max_Z u > max_{S+} u``)
  and ``f(u_Z) < eps``: ``q = (1 - r) q_{u_Z}`` on ``S+`` and mass
  ``r = 1 - exp(f(u_Z) - eps)`` on the lowest-index best state of ``Z``;
* otherwise ``q = q_nu`` with ``f(nu) = eps``, found by Newton's method on the Lagrange
  multiplier ``nu`` (kept inside a bisection bracket, so it always converges).

Special cases: ``u`` constant on ``S+`` (``f = 0``: the value is that constant, or the
first case); ``eps = 0`` (``q = p``); ``p = 0``, a pair without samples (the ball is the
whole simplex: ``max u``). ``f`` is evaluated in a form centred at the mean
``sum p u`` (``log1p``), so that it keeps its relative precision when ``eps`` is small.

The law is given by its support: the next states ``cols[lo:hi]`` (increasing) with
probabilities ``pv[lo:hi]``, and the states ranked by decreasing value (``order``, ties
by index) find the best zero state in O(support): each maximisation costs O(support)
per Newton step, not O(S). :func:`kl_value` and :func:`kl_distribution` take a dense
row, for tests and inspection.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

NEWTON_MAX_STEPS = 200


@nb.njit(cache=True, inline="always")
def _kl_f(cols: np.ndarray, pv: np.ndarray, lo: int, hi: int, u: np.ndarray, top: float,
          c0: float, x: float) -> tuple[float, float]:
    """``(f, df/dnu)`` at ``nu = top + x`` (``top = max_{S+} u``, ``c0 = top - p . u``)."""
    c = x + c0
    logs = 0.0
    tilt = 0.0
    a = 0.0
    b = 0.0
    for k in range(lo, hi):
        p = pv[k]
        w = top - u[cols[k]]
        y = x + w  # nu - u_i > 0
        d = w - c0  # (p . u) - u_i
        z = d / c
        logs += p * (math.log1p(z) if z >= -0.5 else math.log(y / c))
        tilt += p * d / y
        a += p / y
        yy = y * y  # 0.0 when y is subnormal: the slope is then +inf, not an error
        b += p / yy if yy > 0.0 else math.inf
    return logs + math.log1p(-tilt), a - b / a


@nb.njit(cache=True, inline="always")
def _smallest_gap(cols: np.ndarray, lo: int, hi: int, u: np.ndarray, top: float,
                  x: float) -> float:
    """The smallest ``nu - u_i`` on the support at ``nu = top + x``: the tilted weights
    ``p_i / (nu - u_i)`` taken times it stay finite (only their ratios matter)."""
    smallest = math.inf
    for k in range(lo, hi):
        smallest = min(smallest, x + (top - u[cols[k]]))
    return smallest


@nb.njit(cache=True, inline="always")
def _kl_shift(cols: np.ndarray, pv: np.ndarray, lo: int, hi: int, u: np.ndarray, top: float,
              x: float) -> float:
    """``top - q_nu . u`` at ``nu = top + x``: how far the tilted law's mean is below top."""
    num = 0.0
    den = 0.0
    for k in range(lo, hi):
        y = x + (top - u[cols[k]])
        num += pv[k] * (top - u[cols[k]]) / y
        den += pv[k] / y
    if den == math.inf:  # some nu - u_i is so small that 1 / it overflows: rescale
        scale = _smallest_gap(cols, lo, hi, u, top, x)
        num = 0.0
        den = 0.0
        for k in range(lo, hi):
            w = pv[k] * (scale / (x + (top - u[cols[k]])))
            num += w * (top - u[cols[k]])
            den += w
    return num / den


@nb.njit(cache=True)
def _kl_root(cols: np.ndarray, pv: np.ndarray, lo: int, hi: int, u: np.ndarray, top: float,
             c0: float, eps: float) -> float:
    """``x > 0`` with ``f(top + x) = eps`` (``u`` not constant on the support, ``eps > 0``)."""
    var = 0.0
    for k in range(lo, hi):
        d = (top - u[cols[k]]) - c0
        var += pv[k] * d * d
    low = 0.0  # f(top + low) > eps
    high = max(math.sqrt(var / (2.0 * eps)), c0, 1e-300)
    fx, _ = _kl_f(cols, pv, lo, hi, u, top, c0, high)
    while fx > eps:
        low = high
        high *= 2.0
        fx, _ = _kl_f(cols, pv, lo, hi, u, top, c0, high)
    x = high
    for _ in range(NEWTON_MAX_STEPS):
        fx, dfx = _kl_f(cols, pv, lo, hi, u, top, c0, x)
        if fx > eps:
            low = x
        elif fx < eps:
            high = x
        else:
            return x
        # a flat f (the support's values closer than x resolves: nu - u_i all equal in
        # floats) has no Newton step: bisect
        step = x - (fx - eps) / dfx if dfx != 0.0 else 0.5 * (low + high)
        if not (low < step < high):
            step = 0.5 * (low + high)
            if step <= 0.0:  # the midpoint of [0, a subnormal] underflows
                return high  # > 0, and f(top + high) <= eps
        if abs(step - x) <= 1e-15 * x or high - low <= 1e-15 * high:
            return step
        x = step
    return x


@nb.njit(cache=True)
def _kl_solve(cols: np.ndarray, pv: np.ndarray, lo: int, hi: int, eps: float, u: np.ndarray,
              order: np.ndarray) -> tuple[int, float, float, float, int]:
    """``(case, top, c0, x, j)`` describing the maximiser.

    case 0: no samples (``max u``); 1: ``q = p`` (``eps = 0``, or ``u`` constant on the
    support: value ``top``); 2: the tilted law at ``nu = top + x`` and the rest of the mass
    on zero state ``j``; 3: the tilted law at ``nu = top + x`` with ``f(nu) = eps``.
    """
    if hi == lo:
        return 0, 0.0, 0.0, 0.0, -1
    top = -np.inf
    bottom = np.inf
    for k in range(lo, hi):
        top = max(top, u[cols[k]])
        bottom = min(bottom, u[cols[k]])
    u_zero = -np.inf
    j_zero = -1
    for i in order:  # the best state off the support, lowest index among ties
        if not _listed(cols, lo, hi, i):
            u_zero = u[i]
            j_zero = i
            break
    c0 = 0.0
    for k in range(lo, hi):
        c0 += pv[k] * (top - u[cols[k]])
    if u_zero > top and eps > 0.0:
        x0 = u_zero - top
        f0, _ = _kl_f(cols, pv, lo, hi, u, top, c0, x0)
        if f0 < eps:
            return 2, top, c0, x0, j_zero
    if top == bottom or eps <= 0.0:
        return 1, top, c0, 0.0, -1
    return 3, top, c0, _kl_root(cols, pv, lo, hi, u, top, c0, eps), -1


@nb.njit(cache=True, inline="always")
def _listed(cols: np.ndarray, lo: int, hi: int, i: int) -> bool:
    """Whether state ``i`` is in the (increasing) support ``cols[lo:hi]`` (bisection)."""
    end = hi
    while lo < hi:
        mid = (lo + hi) // 2
        if cols[mid] < i:
            lo = mid + 1
        else:
            hi = mid
    return lo < end and cols[lo] == i


@nb.njit(cache=True)
def _kl_value(cols: np.ndarray, pv: np.ndarray, lo: int, hi: int, eps: float, u: np.ndarray,
              order: np.ndarray) -> float:
    """``max q . u`` over the KL ball of radius ``eps`` around the law ``pv[lo:hi]`` on
    ``cols[lo:hi]`` (O(support) per Newton step); ``order`` ranks the states by value."""
    case, top, c0, x, j = _kl_solve(cols, pv, lo, hi, eps, u, order)
    if case == 0:
        return u[order[0]]
    if case == 1:
        if eps <= 0.0:
            value = 0.0
            for k in range(lo, hi):
                value += pv[k] * u[cols[k]]
            return value
        return top
    tilted = top - _kl_shift(cols, pv, lo, hi, u, top, x)
    if case == 2:
        f0, _ = _kl_f(cols, pv, lo, hi, u, top, c0, x)
        r = -math.expm1(f0 - eps)
        return r * u[j] + (1.0 - r) * tilted
    return tilted


@nb.njit(cache=True)
def _support(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The next states with positive probability in ``p`` (increasing) and those
    probabilities."""
    cols = np.flatnonzero(p > 0.0)
    return cols, p[cols]


@nb.njit(cache=True)
def kl_value(p: np.ndarray, eps: float, u: np.ndarray) -> float:
    """The inner maximisation's value, as EVI computes it (for tests and inspection)."""
    cols, pv = _support(p)
    return _kl_value(cols, pv, 0, cols.shape[0], eps, u, np.argsort(-u, kind="mergesort"))


@nb.njit(cache=True)
def kl_distribution(p: np.ndarray, eps: float, u: np.ndarray) -> np.ndarray:
    """The maximising law of the inner problem (for inspection and tests)."""
    n = u.shape[0]
    cols, pv = _support(p)
    hi = cols.shape[0]
    case, top, c0, x, j = _kl_solve(cols, pv, 0, hi, eps, u, np.argsort(-u, kind="mergesort"))
    q = np.zeros(n)
    if case == 0:
        q[np.argmax(u)] = 1.0
        return q
    if case == 1:
        return p / p.sum()
    scale = _smallest_gap(cols, 0, hi, u, top, x)  # the weights taken times it stay finite
    den = 0.0
    for k in range(hi):
        den += pv[k] * (scale / (x + (top - u[cols[k]])))
    r = 0.0
    if case == 2:
        f0, _ = _kl_f(cols, pv, 0, hi, u, top, c0, x)
        r = -math.expm1(f0 - eps)
        q[j] = r
    for k in range(hi):
        q[cols[k]] = (1.0 - r) * (pv[k] * (scale / (x + (top - u[cols[k]])))) / den
    return q
