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
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

NEWTON_MAX_STEPS = 200


@nb.njit(cache=True, inline="always")
def _kl_f(p: np.ndarray, u: np.ndarray, top: float, c0: float, x: float) -> tuple[float, float]:
    """``(f, df/dnu)`` at ``nu = top + x`` (``top = max_{S+} u``, ``c0 = top - p . u``)."""
    c = x + c0
    logs = 0.0
    tilt = 0.0
    a = 0.0
    b = 0.0
    for i in range(u.shape[0]):
        if p[i] > 0.0:
            w = top - u[i]
            y = x + w  # nu - u_i > 0
            d = w - c0  # (p . u) - u_i
            z = d / c
            logs += p[i] * (math.log1p(z) if z >= -0.5 else math.log(y / c))
            tilt += p[i] * d / y
            a += p[i] / y
            yy = y * y  # 0.0 when y is subnormal: the slope is then +inf, not an error
            b += p[i] / yy if yy > 0.0 else math.inf
    return logs + math.log1p(-tilt), a - b / a


@nb.njit(cache=True, inline="always")
def _kl_shift(p: np.ndarray, u: np.ndarray, top: float, x: float) -> float:
    """``top - q_nu . u`` at ``nu = top + x``: how far the tilted law's mean is below top."""
    num = 0.0
    den = 0.0
    for i in range(u.shape[0]):
        if p[i] > 0.0:
            y = x + (top - u[i])
            num += p[i] * (top - u[i]) / y
            den += p[i] / y
    if den == math.inf:  # some nu - u_i is so small that 1 / it overflows: rescale
        scale = _smallest_gap(p, u, top, x)
        num = 0.0
        den = 0.0
        for i in range(u.shape[0]):
            if p[i] > 0.0:
                w = p[i] * (scale / (x + (top - u[i])))
                num += w * (top - u[i])
                den += w
    return num / den


@nb.njit(cache=True, inline="always")
def _smallest_gap(p: np.ndarray, u: np.ndarray, top: float, x: float) -> float:
    """The smallest ``nu - u_i`` on the support at ``nu = top + x``: the tilted weights
    ``p_i / (nu - u_i)`` taken times it stay finite (only their ratios matter)."""
    smallest = math.inf
    for i in range(u.shape[0]):
        if p[i] > 0.0:
            smallest = min(smallest, x + (top - u[i]))
    return smallest


@nb.njit(cache=True)
def _kl_root(p: np.ndarray, u: np.ndarray, top: float, c0: float, eps: float) -> float:
    """``x > 0`` with ``f(top + x) = eps`` (``u`` not constant on the support, ``eps > 0``)."""
    var = 0.0
    for i in range(u.shape[0]):
        if p[i] > 0.0:
            d = (top - u[i]) - c0
            var += p[i] * d * d
    lo = 0.0  # f(top + lo) > eps
    hi = max(math.sqrt(var / (2.0 * eps)), c0, 1e-300)
    fx, _ = _kl_f(p, u, top, c0, hi)
    while fx > eps:
        lo = hi
        hi *= 2.0
        fx, _ = _kl_f(p, u, top, c0, hi)
    x = hi
    for _ in range(NEWTON_MAX_STEPS):
        fx, dfx = _kl_f(p, u, top, c0, x)
        if fx > eps:
            lo = x
        elif fx < eps:
            hi = x
        else:
            return x
        step = x - (fx - eps) / dfx
        if not (lo < step < hi):
            step = 0.5 * (lo + hi)
        if abs(step - x) <= 1e-15 * x or hi - lo <= 1e-15 * hi:
            return step
        x = step
    return x


@nb.njit(cache=True)
def _kl_solve(p: np.ndarray, eps: float, u: np.ndarray) -> tuple[int, float, float, float, int]:
    """``(case, top, c0, x, j)`` describing the maximiser.

    case 0: no samples (``max u``); 1: ``q = p`` (``eps = 0``, or ``u`` constant on the
    support: value ``top``); 2: the tilted law at ``nu = top + x`` and the rest of the mass
    on zero state ``j``; 3: the tilted law at ``nu = top + x`` with ``f(nu) = eps``.
    """
    n = u.shape[0]
    top = -np.inf
    bottom = np.inf
    mass = 0.0
    u_zero = -np.inf
    j_zero = -1
    for i in range(n):
        if p[i] > 0.0:
            mass += p[i]
            top = max(top, u[i])
            bottom = min(bottom, u[i])
        elif u[i] > u_zero:
            u_zero = u[i]
            j_zero = i
    if mass == 0.0:
        return 0, 0.0, 0.0, 0.0, -1
    c0 = 0.0
    for i in range(n):
        if p[i] > 0.0:
            c0 += p[i] * (top - u[i])
    if u_zero > top and eps > 0.0:
        x0 = u_zero - top
        f0, _ = _kl_f(p, u, top, c0, x0)
        if f0 < eps:
            return 2, top, c0, x0, j_zero
    if top == bottom or eps <= 0.0:
        return 1, top, c0, 0.0, -1
    return 3, top, c0, _kl_root(p, u, top, c0, eps), -1


@nb.njit(cache=True)
def _kl_value(p: np.ndarray, eps: float, u: np.ndarray) -> float:
    """``max q . u`` over the KL ball of radius ``eps`` around ``p`` (O(S) per Newton step)."""
    case, top, c0, x, j = _kl_solve(p, eps, u)
    if case == 0:
        return u.max()
    if case == 1:
        if eps <= 0.0:
            value = 0.0
            for i in range(u.shape[0]):
                value += p[i] * u[i]
            return value
        return top
    tilted = top - _kl_shift(p, u, top, x)
    if case == 2:
        f0, _ = _kl_f(p, u, top, c0, x)
        r = -math.expm1(f0 - eps)
        return r * u[j] + (1.0 - r) * tilted
    return tilted


@nb.njit(cache=True)
def kl_value(p: np.ndarray, eps: float, u: np.ndarray) -> float:
    """The inner maximisation's value, as EVI computes it (for tests and inspection)."""
    return _kl_value(p, eps, u)


@nb.njit(cache=True)
def kl_distribution(p: np.ndarray, eps: float, u: np.ndarray) -> np.ndarray:
    """The maximising law of the inner problem (for inspection and tests)."""
    n = u.shape[0]
    case, top, c0, x, j = _kl_solve(p, eps, u)
    q = np.zeros(n)
    if case == 0:
        q[np.argmax(u)] = 1.0
        return q
    if case == 1:
        return p / p.sum()
    scale = _smallest_gap(p, u, top, x)  # the weights taken times it stay finite
    den = 0.0
    for i in range(n):
        if p[i] > 0.0:
            den += p[i] * (scale / (x + (top - u[i])))
    r = 0.0
    if case == 2:
        f0, _ = _kl_f(p, u, top, c0, x)
        r = -math.expm1(f0 - eps)
        q[j] = r
    for i in range(n):
        if p[i] > 0.0:
            q[i] = (1.0 - r) * (p[i] * (scale / (x + (top - u[i])))) / den
    return q
