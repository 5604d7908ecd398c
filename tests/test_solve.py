"""Exact planning (actorrl.solve) against hand computations and independent brute force.

The brute-force references below share no code with actorrl.solve: gains come from
the stationary distributions of every deterministic policy's chain (scipy's strongly
connected components find the closed classes), hitting times from exact linear solves
per policy, and the grid world is checked with linear programming (scipy linprog).
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog
from scipy.sparse.csgraph import connected_components

from actorrl.envs import from_arrays, garnet, gridworld, riverswim
from actorrl.solve import (
    ConvergenceError,
    Solution,
    diameter,
    hitting_times,
    is_communicating,
    optimal_bias,
    optimal_gain,
    optimal_policy,
    require_communicating,
    solve,
)

# Exact values measured with the brute-force references of this file (and recorded so a
# regression in either shows up); see test_riverswim_exact_values.
RIVERSWIM6_GAIN = 0.42862243379946485
RIVERSWIM6_DIAMETER = 14.722337914757734
RIVERSWIM12_GAIN = 0.4285714290049137
RIVERSWIM12_DIAMETER = 34.72222222320556
GRIDWORLD_GAIN = 0.11787980943141071
GRIDWORLD_DIAMETER = 12.223032069970841


# --- independent references -------------------------------------------------------------


def policy_chain(mdp, policy):
    states = np.arange(mdp.n_states)
    return mdp.transitions[states, policy], mdp.rewards[states, policy]


def closed_class_gains(p_pi: np.ndarray, r_pi: np.ndarray) -> list[float]:
    """The gain of each closed (recurrent) class of the chain ``p_pi``."""
    n, labels = connected_components(p_pi > 0, directed=True, connection="strong")
    gains = []
    for c in range(n):
        members = np.flatnonzero(labels == c)
        outside = np.setdiff1d(np.arange(len(p_pi)), members)
        if p_pi[np.ix_(members, outside)].sum() > 0:
            continue  # transient class
        sub = p_pi[np.ix_(members, members)]
        k = len(members)
        lhs = np.vstack([sub.T - np.eye(k), np.ones(k)])
        rhs = np.concatenate([np.zeros(k), [1.0]])
        mu = np.linalg.lstsq(lhs, rhs, rcond=None)[0]
        gains.append(float(mu @ r_pi[members]))
    return gains


def policy_gain(mdp, policy) -> float:
    """Best gain of a closed class of ``policy`` (its gain if it is unichain)."""
    return max(closed_class_gains(*policy_chain(mdp, policy)))


def all_policies(mdp):
    return (np.array(pol) for pol in itertools.product(range(mdp.n_actions), repeat=mdp.n_states))


def brute_force_gain(mdp) -> float:
    """rho* of a communicating MDP: the best closed class over all deterministic policies."""
    return max(policy_gain(mdp, pol) for pol in all_policies(mdp))


def policy_hitting_times(p_pi: np.ndarray, target: int) -> np.ndarray:
    """Expected steps to reach ``target`` under a fixed chain (inf where not almost sure)."""
    n = len(p_pi)
    adj = p_pi > 0
    adj[target, :] = False  # the target is absorbing for this question
    reach = adj | np.eye(n, dtype=bool)
    for k in range(n):  # Warshall transitive closure
        reach |= reach[:, [k]] & reach[[k], :]
    dead = ~reach[:, target]  # cannot reach the target at all
    doomed = reach[:, dead].any(axis=1)  # may fall into a dead state
    finite = np.flatnonzero(~doomed & (np.arange(n) != target))
    times = np.full(n, np.inf)
    times[target] = 0.0
    sub = p_pi[np.ix_(finite, finite)]
    times[finite] = np.linalg.solve(np.eye(len(finite)) - sub, np.ones(len(finite)))
    return times


def brute_force_diameter(mdp) -> float:
    best = np.full((mdp.n_states, mdp.n_states), np.inf)  # best[s, target]
    for pol in all_policies(mdp):
        p_pi, _ = policy_chain(mdp, pol)
        for target in range(mdp.n_states):
            best[:, target] = np.minimum(best[:, target], policy_hitting_times(p_pi, target))
    np.fill_diagonal(best, 0.0)
    return float(best.max())


def lp_gain(mdp) -> float:
    """The average-reward dual LP: max sum x r over stationary state-action frequencies."""
    s, a = mdp.n_states, mdp.n_actions
    flow = np.zeros((s, s * a))
    for t in range(s):
        flow[t] = (np.arange(s * a) // a == t).astype(float)
    flow -= mdp.transitions.reshape(s * a, s).T
    a_eq = np.vstack([flow, np.ones(s * a)])
    b_eq = np.concatenate([np.zeros(s), [1.0]])
    res = linprog(-mdp.rewards.ravel(), A_eq=a_eq, b_eq=b_eq, bounds=(0, None), method="highs")
    assert res.status == 0
    return -res.fun


def lp_hitting_times(mdp, target: int) -> np.ndarray:
    """SSP primal LP: max sum T s.t. T(s) <= 1 + sum_{s' != target} P(s, a, s') T(s')."""
    s, a = mdp.n_states, mdp.n_actions
    others = np.flatnonzero(np.arange(s) != target)
    rows, rhs = [], []
    for i, state in enumerate(others):
        for action in range(a):
            row = -mdp.transitions[state, action, others].copy()
            row[i] += 1.0
            rows.append(row)
            rhs.append(1.0)
    res = linprog(-np.ones(len(others)), A_ub=np.array(rows), b_ub=rhs, bounds=(0, None))
    assert res.status == 0
    times = np.zeros(s)
    times[others] = res.x
    return times


def optimality_residual(mdp, gain: float, bias: np.ndarray) -> float:
    """max_s |max_a (r + P h)(s) - gain - h(s)|."""
    values = mdp.rewards + mdp.transitions @ bias
    return float(np.abs(values.max(axis=1) - gain - bias).max())


# --- hand-computed MDPs ---------------------------------------------------------------------


def two_state_deterministic():
    # s0: a0 stays (r=0.2), a1 moves to s1 (r=0). s1: a0 stays (r=0.6), a1 moves to s0 (r=0).
    # rho* = 0.6 (go to s1, stay). Bias with min 0: at s0 the optimal move is a1, so
    # 0.6 + h0 = 0 + h1 -> h = (0, 0.6); at s1 staying gives 0.6 + 0.6 >= h0 = 0.
    # Policy (a1, a0). Every move is deterministic, one step each way: D = 1.
    p = np.zeros((2, 2, 2))
    p[0, 0, 0] = p[0, 1, 1] = p[1, 0, 1] = p[1, 1, 0] = 1.0
    r = np.array([[0.2, 0.0], [0.6, 0.0]])
    return from_arrays(p, r)


def test_two_state_deterministic():
    mdp = two_state_deterministic()
    res = solve(mdp)
    assert isinstance(res, Solution)
    assert res.gain == pytest.approx(0.6, abs=1e-10)
    np.testing.assert_allclose(res.bias, [0.0, 0.6], atol=1e-9)
    assert res.policy.tolist() == [1, 0]
    assert res.policy.dtype == np.int64
    assert res.iterations >= 1
    assert diameter(mdp) == pytest.approx(1.0, abs=1e-12)
    assert optimal_gain(mdp) == pytest.approx(0.6, abs=1e-10)
    np.testing.assert_allclose(optimal_bias(mdp), [0.0, 0.6], atol=1e-9)
    assert optimal_policy(mdp).tolist() == [1, 0]


def test_periodic_chain_needs_the_aperiodicity_transform():
    # One action that swaps the two states (period 2), r = (1, 0). Plain value iteration
    # oscillates; the transform converges. Gain 1/2; 0.5 + h0 = 1 + h1 and 0.5 + h1 = h0
    # give h0 - h1 = 0.5, so h = (0.5, 0). D = 1.
    p = np.array([[[0.0, 1.0]], [[1.0, 0.0]]])
    mdp = from_arrays(p, [[1.0], [0.0]])
    res = solve(mdp)
    assert res.gain == pytest.approx(0.5, abs=1e-10)
    np.testing.assert_allclose(res.bias, [0.5, 0.0], atol=1e-9)
    assert res.policy.tolist() == [0, 0]
    assert diameter(mdp) == pytest.approx(1.0)
    with pytest.raises(ConvergenceError, match="max_iter=200"):
        solve(mdp, tau=1.0, max_iter=200)  # no transform: the span stays 1


def three_state_ring():
    # A ring 0 -> 1 -> 2 -> 0. Action 0 "stay" (prob 1), action 1 "advance": next state
    # w.p. 1/2, stay w.p. 1/2. r(s, advance) = 0.5, r(2, stay) = 0.9, other stays 0.
    # rho* = 0.9 (reach 2 and stay). With g = 0.9: state 1 advances,
    # 0.9 + h1 = 0.5 + (h1 + h2)/2 -> h1 = h2 - 0.8; state 0: h0 = h1 - 0.8. With min 0:
    # h = (0, 0.8, 1.6). Checks: stay at 1 gives 0 + 0.8 < 1.7; advance at 2 gives
    # 0.5 + (1.6 + 0)/2 = 1.3 < 0.9 + 1.6. Policy (1, 1, 0). Hitting s+2 (mod 3) needs two
    # advances of mean 2 steps each: D = 4.
    p = np.zeros((3, 2, 3))
    for s in range(3):
        p[s, 0, s] = 1.0
        p[s, 1, s] = 0.5
        p[s, 1, (s + 1) % 3] = 0.5
    r = np.array([[0.0, 0.5], [0.0, 0.5], [0.9, 0.5]])
    return from_arrays(p, r)


def test_three_state_ring():
    mdp = three_state_ring()
    res = solve(mdp)
    assert res.gain == pytest.approx(0.9, abs=1e-10)
    np.testing.assert_allclose(res.bias, [0.0, 0.8, 1.6], atol=1e-8)
    assert res.policy.tolist() == [1, 1, 0]
    assert diameter(mdp) == pytest.approx(4.0, rel=1e-12)
    np.testing.assert_allclose(hitting_times(mdp, 0), [0.0, 4.0, 2.0], rtol=1e-12)


def test_diameter_picks_the_fastest_action():
    # s0: a0 reaches s1 w.p. 1/2, a1 w.p. 1/4 (else stay); s1: both actions return
    # to s0 for sure. T(s0 -> s1) = min(2, 4) = 2, T(s1 -> s0) = 1: D = 2.
    p = np.array([[[0.5, 0.5], [0.75, 0.25]], [[1.0, 0.0], [1.0, 0.0]]])
    mdp = from_arrays(p, np.zeros((2, 2)))
    assert diameter(mdp) == pytest.approx(2.0, rel=1e-12)
    assert brute_force_diameter(mdp) == pytest.approx(2.0, rel=1e-12)


def test_diameter_takes_a_detour():
    # s0 -> s2 directly only w.p. 0.1 per try (10 steps), or via s1 in 2 steps.
    # s1: a0 -> s2, a1 -> s0. s2: both actions -> s0. Times: to s2 from s0 is 2,
    # from s1 is 1; to s0 is 1 from s1 and s2; to s1 is 1 from s0, 2 from s2: D = 2.
    p = np.zeros((3, 2, 3))
    p[0, 0, 2], p[0, 0, 0] = 0.1, 0.9
    p[0, 1, 1] = 1.0
    p[1, 0, 2] = p[1, 1, 0] = 1.0
    p[2, :, 0] = 1.0
    mdp = from_arrays(p, np.zeros((3, 2)))
    np.testing.assert_allclose(hitting_times(mdp, 2), [2.0, 1.0, 0.0])
    assert diameter(mdp) == pytest.approx(2.0)


def test_ties_go_to_the_lowest_action():
    p = np.zeros((2, 3, 2))
    p[:, :, :] = 0.5
    r = np.array([[0.3, 0.7, 0.7], [0.2, 0.2, 0.2]])
    assert optimal_policy(from_arrays(p, r)).tolist() == [1, 0]


def test_numerical_ties_go_to_the_lowest_action():
    # States 0 and 2 both pay 0.55 and return to 1, so h0 == h2 exactly. At state 1 the
    # two actions are equal in exact arithmetic (0.3 h0 vs 0.1 h0 + 0.2 h2) but rounding
    # makes action 1 look better by ~3e-17: the tie tolerance still picks action 0.
    p = np.zeros((3, 2, 3))
    p[0, :, 1] = p[2, :, 1] = 1.0
    p[1, 0] = [0.3, 0.7, 0.0]
    p[1, 1] = [0.1, 0.7, 0.2]
    r = np.zeros((3, 2))
    r[[0, 2]] = 0.55
    assert optimal_policy(from_arrays(p, r)).tolist() == [0, 0, 0]


def test_single_state():
    mdp = from_arrays([[[1.0], [1.0]]], [[0.25, 0.75]])
    res = solve(mdp)
    assert res.gain == pytest.approx(0.75)
    assert res.bias.tolist() == [0.0]
    assert res.policy.tolist() == [1]
    assert diameter(mdp) == 0.0
    assert is_communicating(mdp)


def test_results_are_read_only():
    res = solve(three_state_ring())
    with pytest.raises(ValueError):
        res.bias[0] = 1.0
    with pytest.raises(ValueError):
        res.policy[0] = 1


# --- non-communicating MDPs -------------------------------------------------------------------


def two_absorbing_states():
    # Two absorbing states with rewards 0 and 1: the optimal gain depends on the start.
    p = np.array([[[1.0, 0.0]], [[0.0, 1.0]]])
    return from_arrays(p, [[0.0], [1.0]])


def test_not_communicating():
    mdp = two_absorbing_states()
    assert not is_communicating(mdp)
    assert diameter(mdp) == float("inf")
    with pytest.raises(ValueError, match=r"state 0 \('s0'\) cannot reach state 1 \('s1'\)"):
        require_communicating(mdp)
    with pytest.raises(ConvergenceError, match=r"max_iter=50 .*not communicating"):
        solve(mdp, max_iter=50)
    with pytest.raises(ConvergenceError, match="max_iter=30"):
        optimal_gain(mdp, max_iter=30)


def test_require_communicating_one_way():
    # s1 can reach s0, but nothing leaves s0.
    p = np.array([[[1.0, 0.0]], [[0.5, 0.5]]])
    mdp = from_arrays(p, [[0.0], [0.0]], state_names=("left", "right"))
    with pytest.raises(ValueError, match=r"state 0 \('left'\) cannot reach state 1 \('right'\)"):
        require_communicating(mdp)
    require_communicating(three_state_ring())  # no error


def test_weakly_communicating_gain():
    # s0 is transient (it can leave, never return); {s1, s2} communicate. rho* = 0.5.
    p = np.zeros((3, 1, 3))
    p[0, 0, 1] = 1.0
    p[1, 0, 2] = p[2, 0, 1] = 1.0
    mdp = from_arrays(p, [[1.0], [0.0], [1.0]])
    assert not is_communicating(mdp)
    assert optimal_gain(mdp) == pytest.approx(0.5, abs=1e-10)
    assert diameter(mdp) == float("inf")


def test_hitting_times_avoid_dead_ends():
    # Target s1. From s0, a0 reaches s1 w.p. 1/2 but falls into the trap s2 w.p. 1/2;
    # a1 reaches s1 w.p. 0.1 and stays otherwise. Only a1 is proper: T(s0) = 10.
    p = np.zeros((3, 2, 3))
    p[0, 0, 1] = p[0, 0, 2] = 0.5
    p[0, 1, 1], p[0, 1, 0] = 0.1, 0.9
    p[1, :, 0] = 1.0
    p[2, :, 2] = 1.0
    mdp = from_arrays(p, np.zeros((3, 2)))
    times = hitting_times(mdp, 1)
    assert times[0] == pytest.approx(10.0)
    assert times[1] == 0.0
    assert times[2] == np.inf
    with pytest.raises(ValueError, match="target"):
        hitting_times(mdp, 3)


def test_invalid_arguments():
    mdp = three_state_ring()
    with pytest.raises(ValueError, match="tol"):
        solve(mdp, tol=0.0)
    with pytest.raises(ValueError, match="tau"):
        solve(mdp, tau=0.0)


# --- brute force on random MDPs ----------------------------------------------------------------

small_garnets = st.builds(
    lambda s, a, b, seed: garnet(s, a, min(b, s), seed),
    s=st.integers(1, 4),
    a=st.integers(1, 3),
    b=st.integers(1, 4),
    seed=st.integers(0, 2**32 - 1),
)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(small_garnets)
def test_gain_matches_brute_force(mdp):
    res = solve(mdp)
    best = brute_force_gain(mdp)
    assert res.gain == pytest.approx(best, abs=1e-9)
    # The returned policy really attains rho*, and the bias solves the optimality equation.
    assert policy_gain(mdp, res.policy) == pytest.approx(best, abs=1e-8)
    assert optimality_residual(mdp, res.gain, res.bias) < 1e-8
    assert res.bias.min() == 0.0


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(small_garnets)
def test_diameter_matches_brute_force(mdp):
    assert diameter(mdp) == pytest.approx(brute_force_diameter(mdp), rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("seed", range(3))
def test_larger_garnet_against_lp(seed):
    mdp = garnet(12, 3, 3, seed)
    assert optimal_gain(mdp) == pytest.approx(lp_gain(mdp), abs=1e-7)
    for target in (0, 5, 11):
        np.testing.assert_allclose(
            hitting_times(mdp, target), lp_hitting_times(mdp, target), rtol=1e-6, atol=1e-9
        )


# --- the paper's environments --------------------------------------------------------------------


def test_riverswim_exact_values():
    mdp = riverswim(6)
    all_right = np.ones(6, dtype=int)
    # Brute force over the 64 deterministic policies: "right" everywhere is the unique best.
    gains = {tuple(pol): policy_gain(mdp, pol) for pol in all_policies(mdp)}
    best = max(gains, key=gains.get)
    assert best == tuple(all_right)
    runner_up = max(g for pol, g in gains.items() if pol != best)
    assert gains[best] - runner_up > 1e-3
    exact_gain = gains[best]
    assert exact_gain == pytest.approx(RIVERSWIM6_GAIN, abs=1e-14)
    # Its bias from the linear system g + h = r + P h with h[0] = 0.
    p_pi, r_pi = policy_chain(mdp, all_right)
    lhs = np.eye(6) - p_pi
    lhs[:, 0] = 1.0  # the unknown in column 0 is g, since h[0] = 0
    solution = np.linalg.solve(lhs, r_pi)
    exact_bias = np.concatenate([[0.0], solution[1:]])
    assert solution[0] == pytest.approx(exact_gain, abs=1e-14)

    res = solve(mdp)
    assert res.gain == pytest.approx(exact_gain, abs=1e-10)
    np.testing.assert_allclose(res.bias, exact_bias - exact_bias.min(), atol=1e-8)
    assert res.policy.tolist() == [1] * 6
    assert optimal_policy(mdp).tolist() == [1] * 6

    exact_d = brute_force_diameter(mdp)
    assert exact_d == pytest.approx(RIVERSWIM6_DIAMETER, rel=1e-12)
    assert diameter(mdp) == pytest.approx(exact_d, rel=1e-12)
    print(f"riverswim6: gain {exact_gain!r}, bias {exact_bias.tolist()}, diameter {exact_d!r}")


def test_riverswim12_values():
    mdp = riverswim(12)
    # Gain of "right" everywhere by its stationary distribution; the LP gives rho*.
    exact_gain = policy_gain(mdp, np.ones(12, dtype=int))
    assert exact_gain == pytest.approx(lp_gain(mdp), abs=1e-8)
    assert exact_gain == pytest.approx(RIVERSWIM12_GAIN, abs=1e-14)
    assert optimal_gain(mdp) == pytest.approx(exact_gain, abs=1e-10)
    assert optimal_policy(mdp).tolist() == [1] * 12
    # Diameter: the SSP linear programme per target, a different method.
    lp_d = max(lp_hitting_times(mdp, t).max() for t in range(12))
    assert lp_d == pytest.approx(RIVERSWIM12_DIAMETER, rel=1e-7)
    # Going right from the left end to the right end is the worst pair; exactly
    # solvable as a chain: hitting times under "right" everywhere.
    p_pi, _ = policy_chain(mdp, np.ones(12, dtype=int))
    exact_d = policy_hitting_times(p_pi, 11)[0]
    assert exact_d == pytest.approx(RIVERSWIM12_DIAMETER, rel=1e-12)
    assert diameter(mdp) == pytest.approx(exact_d, rel=1e-12)
    print(f"riverswim12: gain {exact_gain!r}, diameter {exact_d!r}")


def test_gridworld_values():
    mdp = gridworld()
    assert is_communicating(mdp)
    res = solve(mdp)
    assert res.gain == pytest.approx(lp_gain(mdp), abs=1e-8)
    assert res.gain == pytest.approx(GRIDWORLD_GAIN, abs=1e-9)
    assert policy_gain(mdp, res.policy) == pytest.approx(res.gain, abs=1e-9)
    assert optimality_residual(mdp, res.gain, res.bias) < 1e-8
    # Symmetric under transposition: at (1, 1) down and right tie, so down (1) wins;
    # at (2, 2) up and left tie, so up (0) wins.
    assert res.policy[mdp.state_of(1, 1)] == 1
    assert res.policy[mdp.state_of(2, 2)] == 0
    lp_times = np.array([lp_hitting_times(mdp, t) for t in range(mdp.n_states)])
    times = np.array([hitting_times(mdp, t) for t in range(mdp.n_states)])
    np.testing.assert_allclose(times, lp_times, rtol=1e-7, atol=1e-9)
    d = diameter(mdp)
    assert d == pytest.approx(lp_times.max(), rel=1e-7)
    assert d == pytest.approx(GRIDWORLD_DIAMETER, rel=1e-10)
    print(f"gridworld: gain {res.gain!r}, diameter {d!r}")


def test_the_gain_is_exact_to_machine_precision():
    # RVI stops at tol = 1e-10; the greedy policy's Poisson equation then gives rho*.
    assert optimal_gain(riverswim(6)) == pytest.approx(RIVERSWIM6_GAIN, abs=1e-14)
    assert optimal_gain(riverswim(6), tol=1e-6) == pytest.approx(RIVERSWIM6_GAIN, abs=1e-14)


def test_solutions_are_kept_by_contents_and_bounded():
    from actorrl import solve as solve_module
    from actorrl.envs import from_arrays, riverswim

    mdp = riverswim(6)
    first = solve_module.solve(mdp)
    assert solve_module.solve(riverswim(6)) is first  # equal contents: solved once
    rewards = mdp.rewards.copy()
    rewards[0, 0] += 0.5
    other = solve_module.solve(from_arrays(mdp.transitions, rewards))
    assert other.gain != first.gain  # other contents: solved anew
    for k in range(solve_module.SOLVED_KEPT + 2):
        solve_module.solve(mdp, tol=1e-10 / (k + 2))
    assert len(solve_module._SOLVED) == solve_module.SOLVED_KEPT


@pytest.mark.parametrize("warm", ["kept", "improper", "suboptimal"])
def test_hitting_times_do_not_depend_on_the_value_iteration_warm_start(monkeypatch, warm):
    """Policy iteration ends at the optimum whatever value iteration hands it: its own
    policy, an improper one (all self-loops: refused, the proper start is used) or a
    proper but slow one (improved)."""
    from actorrl import solve as solve_module

    p = np.zeros((4, 2, 4))  # a chain 0-1-2-3: a0 stays put, a1 moves on w.p. 1/2
    for s in range(4):
        p[s, 0, s] = 1.0
        p[s, 1, (s + 1) % 4] = p[s, 1, s] = 0.5
    p[1, 0, 1], p[1, 0, 2] = 0.9, 0.1  # at s1, a0 moves on w.p. 0.1 only: slow, proper
    mdp = from_arrays(p, np.zeros((4, 2)))
    want = lp_hitting_times(mdp, 3)
    original = solve_module._ssp_sweeps
    forced = {"improper": np.zeros(4, dtype=np.int64),
              "suboptimal": np.array([1, 0, 1, 1])}

    def sweeps(*args):
        policy = original(*args)
        return forced.get(warm, policy)

    monkeypatch.setattr(solve_module, "_ssp_sweeps", sweeps)
    np.testing.assert_allclose(hitting_times(mdp, 3), want, rtol=1e-12)
