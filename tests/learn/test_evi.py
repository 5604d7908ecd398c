"""EVI's inner maximisation against a linear program, and its policy against brute force."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from actorrl.envs import from_arrays
from actorrl.learn.evi import extended_value_iteration, optimistic_distribution, optimistic_value
from actorrl.solve import optimal_gain


def _lp_optimistic_value(p_hat: np.ndarray, radius: float, u: np.ndarray) -> float:
    """max u.p over the simplex with ||p - p_hat||_1 <= radius (variables p, e)."""
    n = len(u)
    cost = np.concatenate([-u, np.zeros(n)])
    eye = np.eye(n)
    a_ub = np.block([[eye, -eye], [-eye, -eye], [np.zeros((1, n)), np.ones((1, n))]])
    b_ub = np.concatenate([p_hat, -p_hat, [radius]])
    a_eq = np.concatenate([np.ones(n), np.zeros(n)])[None, :]
    res = linprog(cost, A_ub=a_ub, b_ub=b_ub, A_eq=a_eq, b_eq=[1.0], bounds=(0, None))
    assert res.status == 0, res.message
    return -res.fun


@st.composite
def inner_problems(draw):
    n = draw(st.integers(1, 7))
    weights = draw(st.lists(st.integers(0, 20), min_size=n, max_size=n))
    if sum(weights) == 0:
        weights[0] = 1
    p_hat = np.array(weights, dtype=float) / sum(weights)
    # Integer-valued u makes ties common, which is where index mistakes hide.
    u = np.array(draw(st.lists(st.integers(-3, 3), min_size=n, max_size=n)), dtype=float)
    u += np.array(draw(st.lists(st.floats(0, 1e-3), min_size=n, max_size=n)))
    radius = draw(st.floats(0.0, 2.5))
    return p_hat, radius, u


@settings(max_examples=300, deadline=None)
@given(inner_problems())
def test_inner_maximisation_matches_linear_program(problem):
    p_hat, radius, u = problem
    value = optimistic_value(p_hat, radius, u)  # what EVI's hot loop computes
    p = optimistic_distribution(p_hat, radius, u)
    assert np.all(p >= -1e-12)
    assert p.sum() == pytest.approx(1.0, abs=1e-12)
    assert np.abs(p - p_hat).sum() <= radius + 1e-9
    assert p @ u == pytest.approx(value, abs=1e-12)
    # HiGHS solves to about 1e-7; the exact vertex optimum is checked where enumerable.
    assert value == pytest.approx(_lp_optimistic_value(p_hat, radius, u), abs=1e-6)
    if len(u) <= 3 and radius > 1e-6:  # vertex enumeration is ill-conditioned below
        best_vertex = max(v @ u for v in _polytope_vertices(p_hat, radius))
        assert value == pytest.approx(best_vertex, abs=1e-9)


def test_inner_maximisation_moves_mass_from_worst_states_first():
    p_hat = np.array([0.25, 0.25, 0.25, 0.25])
    u = np.array([0.0, 3.0, 1.0, 2.0])  # best 1, worst 0 then 2
    p = optimistic_distribution(p_hat, 0.8, u)
    np.testing.assert_allclose(p, [0.0, 0.65, 0.1, 0.25])


def test_inner_maximisation_with_no_data_puts_all_mass_on_the_best_state():
    p = optimistic_distribution(np.zeros(3), 5.0, np.array([1.0, 2.0, 2.0]))
    np.testing.assert_array_equal(p, [0.0, 1.0, 0.0])  # ties: lowest index ranks higher


def _polytope_vertices(p_hat: np.ndarray, radius: float) -> list[np.ndarray]:
    """Vertices of {p >= 0, sum p = 1, ||p - p_hat||_1 <= radius} by brute force."""
    n = len(p_hat)
    rows, rhs = [], []
    for signs in itertools.product((-1.0, 1.0), repeat=n):
        rows.append(np.array(signs))
        rhs.append(radius + np.dot(signs, p_hat))
    for j in range(n):
        row = np.zeros(n)
        row[j] = -1.0
        rows.append(row)
        rhs.append(0.0)
    rows, rhs = np.array(rows), np.array(rhs)
    vertices: list[np.ndarray] = []
    for active in itertools.combinations(range(len(rows)), n - 1):
        system = np.vstack([np.ones(n), rows[list(active)]])
        if abs(np.linalg.det(system)) < 1e-12:
            continue
        p = np.linalg.solve(system, np.concatenate([[1.0], rhs[list(active)]]))
        if np.all(rows @ p <= rhs + 1e-9) and not any(np.allclose(p, v) for v in vertices):
            vertices.append(p)
    return vertices


def _extended_gain(p_hat, d, r_tilde, policy=None) -> float:
    """Optimal gain of the extended MDP (restricted to ``policy``'s actions if given)."""
    n_states, n_actions = r_tilde.shape
    choices = []
    for s in range(n_states):
        actions = range(n_actions) if policy is None else [policy[s]]
        choices.append(
            [(r_tilde[s, a], v) for a in actions for v in _polytope_vertices(p_hat[s, a], d[s, a])]
        )
    width = max(len(c) for c in choices)
    transitions = np.zeros((n_states, width, n_states))
    rewards = np.zeros((n_states, width))
    for s, options in enumerate(choices):
        for j in range(width):
            reward, law = options[min(j, len(options) - 1)]
            transitions[s, j] = np.clip(law, 0.0, None) / np.clip(law, 0.0, None).sum()
            rewards[s, j] = reward
    scale = max(1.0, rewards.max())
    return optimal_gain(from_arrays(transitions, rewards / scale)) * scale


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10_000))
def test_evi_policy_is_eps_optimal_on_tiny_extended_mdps(seed):
    rng = np.random.default_rng(seed)
    n_states, n_actions = int(rng.integers(2, 4)), 2
    counts = rng.integers(0, 6, size=(n_states, n_actions, n_states)).astype(float)
    counts[counts.sum(axis=2) == 0, 0] = 1.0
    p_hat = counts / counts.sum(axis=2, keepdims=True)
    d = rng.uniform(0.0, 1.0, size=(n_states, n_actions))
    r_tilde = rng.uniform(0.0, 1.0, size=(n_states, n_actions))
    eps = 1e-6
    policy, iterations, _ = extended_value_iteration(p_hat, d, r_tilde, eps, 100_000)
    assert iterations > 0
    best = _extended_gain(p_hat, d, r_tilde)
    assert _extended_gain(p_hat, d, r_tilde, policy) >= best - 2 * eps - 1e-9


def test_evi_reports_the_iteration_cap():
    # A periodic two-state chain: u oscillates, so a span below 1e-300 is never reached.
    p_hat = np.array([[[0.0, 1.0]], [[1.0, 0.0]]])
    r_tilde = np.array([[1.0], [0.0]])
    policy, iterations, _ = extended_value_iteration(p_hat, np.zeros((2, 1)), r_tilde, 1e-300, 50)
    assert iterations == -50
    np.testing.assert_array_equal(policy, [0, 0])


def test_evi_breaks_action_ties_towards_the_lowest_index():
    p_hat = np.full((2, 3, 2), 0.5)
    policy, iterations, _ = extended_value_iteration(
        p_hat, np.zeros((2, 3)), np.full((2, 3), 0.3), 1e-9, 100
    )
    assert iterations > 0
    np.testing.assert_array_equal(policy, [0, 0])
