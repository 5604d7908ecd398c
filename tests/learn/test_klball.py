"""The KL-ball inner maximisation against its convex dual, an optimiser and brute force."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from oracles import klucrl as oracle
from scipy.optimize import minimize

from actorrl.learn.klball import kl_distribution, kl_value


@st.composite
def kl_problems(draw, max_states=7):
    n = draw(st.integers(1, max_states))
    weights = draw(st.lists(st.integers(0, 20), min_size=n, max_size=n))
    if sum(weights) == 0:
        weights[0] = 1
    p = np.array(weights, dtype=float) / sum(weights)
    # Integer-valued u makes ties common (within the support and with zero states).
    u = np.array(draw(st.lists(st.integers(-3, 3), min_size=n, max_size=n)), dtype=float)
    if draw(st.booleans()):
        u += np.array(draw(st.lists(st.floats(0, 1e-3), min_size=n, max_size=n)))
    eps = draw(st.floats(1e-4, 5.0))
    return p, eps, u


@settings(max_examples=300, deadline=None)
@given(kl_problems())
# a zero-count state a subnormal above the support's one value: nu - u_i squared is 0.0
@example((np.array([1.0, 0.0]), 1.0, np.array([0.0, 5e-324])))
def test_kl_maximisation_matches_the_dual(problem):
    p, eps, u = problem
    value = kl_value(p, eps, u)
    q = kl_distribution(p, eps, u)
    assert np.all(q >= 0.0)
    assert q.sum() == pytest.approx(1.0, abs=1e-12)
    assert oracle.kl_divergence(p, q) <= eps * (1 + 1e-9) + 1e-12
    assert q @ u == pytest.approx(value, abs=1e-10)
    assert value == pytest.approx(oracle.kl_value(p, eps, u), abs=1e-9)


@settings(max_examples=40, deadline=None)
@given(kl_problems(max_states=3))
# a ball too small to hold a grid point: p itself is the feasible candidate
@example((np.array([0.05, 0.95]), 1e-4, np.array([0.0, 0.0])))
# support values a subnormal apart: f is flat in floats near the root (no Newton step)
@example((np.array([0.0, 0.5, 0.5]), 1.0, np.array([0.0, 0.0, 5e-324])))
def test_kl_maximisation_beats_an_optimiser_and_a_simplex_grid(problem):
    p, eps, u = problem
    value = kl_value(p, eps, u)
    grid = 150
    best = float(p @ u)  # p is in its own ball (a small ball may hold no grid point)
    for i, j in itertools.product(range(grid + 1), repeat=2):
        if i + j <= grid:
            q = np.zeros(len(u))
            q[: min(3, len(u))] = [i / grid, j / grid, (grid - i - j) / grid][: len(u)]
            if abs(q.sum() - 1) < 1e-12 and oracle.kl_divergence(p, q) <= eps:
                best = max(best, q @ u)
    assert best <= value + 1e-12  # nothing feasible is better
    assert best >= value - (u.max() - u.min()) * 0.05 - 1e-12  # and the grid comes close
    if len(u) == 3:
        res = minimize(
            lambda q: -(q @ u), p * 0.98 + 0.02 / 3, method="SLSQP", bounds=[(1e-12, 1)] * 3,
            constraints=[{"type": "eq", "fun": lambda q: q.sum() - 1},
                         {"type": "ineq", "fun": lambda q: eps - oracle.kl_divergence(p, q)}],
        )
        if res.success:
            assert -res.fun <= value + 1e-6


def test_kl_moves_mass_to_an_unseen_best_state_when_the_ball_allows():
    p = np.array([0.5, 0.5, 0.0])
    u = np.array([0.0, 1.0, 2.0])
    q = kl_distribution(p, 1.0, u)
    assert q[2] > 0.0
    assert oracle.kl_divergence(p, q) == pytest.approx(1.0, abs=1e-12)
    # A small ball: the unseen state is too costly; the mass shifts within the support.
    q = kl_distribution(p, 0.01, u)
    assert q[2] == 0.0 and q[1] > 0.5


def test_kl_special_cases():
    u = np.array([1.0, 3.0, 2.0])
    assert kl_value(np.zeros(3), 0.5, u) == 3.0  # no samples: the whole simplex
    assert kl_value(np.array([0.2, 0.3, 0.5]), 0.0, u) == pytest.approx(0.2 + 0.9 + 1.0)
    # u constant on the support, an unseen state above it: mass 1 - exp(-eps) moves there.
    value = kl_value(np.array([0.5, 0.0, 0.5]), 0.3, np.array([1.0, 3.0, 1.0]))
    assert value == pytest.approx(1.0 + 2.0 * (1 - math.exp(-0.3)), abs=1e-14)
    assert kl_value(np.array([1.0, 0.0, 0.0]), 0.3, np.array([2.0, 1.0, 0.0])) == 2.0


def test_kl_keeps_its_precision_for_tiny_radii():
    rng = np.random.default_rng(5)
    for _ in range(50):
        p = rng.dirichlet(np.ones(6))
        u = rng.uniform(0, 10, size=6)
        for eps in (1e-6, 1e-8):
            q = kl_distribution(p, eps, u)
            assert oracle.kl_divergence(p, q) == pytest.approx(eps, rel=1e-5)
            # The first-order expansion: value - p.u ~ sqrt(2 eps Var_p(u)).
            spread = math.sqrt(2 * eps * (p @ u**2 - (p @ u) ** 2))
            assert kl_value(p, eps, u) - p @ u == pytest.approx(spread, rel=1e-2)
