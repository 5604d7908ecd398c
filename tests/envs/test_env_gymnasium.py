"""from_gymnasium(): toy-text P tables, with a fake env and (if installed) Gymnasium."""

from __future__ import annotations

import sys
import types
import warnings

import numpy as np
import pytest

from actorrl.envs import from_gymnasium
from actorrl.solve import diameter, is_communicating, optimal_gain


def fake_env(table, n_states, n_actions, initial=None, wrapped=True):
    base = types.SimpleNamespace(
        P=table,
        observation_space=types.SimpleNamespace(n=n_states),
        action_space=types.SimpleNamespace(n=n_actions),
    )
    if initial is not None:
        base.initial_state_distrib = np.asarray(initial)
    return types.SimpleNamespace(unwrapped=base) if wrapped else base


def test_gymnasium_is_not_imported():
    # Importing actorrl.envs must not pull in gymnasium (an optional extra).
    code = "import sys, actorrl.envs; assert 'gymnasium' not in sys.modules"
    import subprocess

    subprocess.run([sys.executable, "-c", code], check=True)


def test_merge_duplicates_and_restart_terminals():
    # State 0, action 0: two entries for successor 1 (merged) and a terminal outcome
    # (reward 1) that restarts from the initial law (0.5, 0.5, 0).
    table = {
        0: {0: [(0.25, 1, 0.0, False), (0.25, 1, 0.0, False), (0.5, 2, 1.0, True)],
            1: [(1.0, 0, 0.0, False)]},
        1: {0: [(1.0, 0, 0.5, False)], 1: [(1.0, 0, 0.0, False)]},
        2: {0: [(1.0, 2, 0.0, True)], 1: [(1.0, 2, 0.0, True)]},
    }  # fmt: skip
    mdp = from_gymnasium(fake_env(table, 3, 2, initial=[0.5, 0.5, 0.0]))
    np.testing.assert_allclose(mdp.transitions[0, 0], [0.25, 0.75, 0.0])
    np.testing.assert_allclose(mdp.transitions[2, 1], [0.5, 0.5, 0.0])
    np.testing.assert_allclose(mdp.rewards[0], [0.5, 0.0])
    np.testing.assert_allclose(mdp.rewards[1], [0.5, 0.0])
    np.testing.assert_allclose(mdp.initial, [0.5, 0.5, 0.0])
    assert mdp.deterministic_rewards is False  # (0, 0) pays 0 or 1
    assert mdp.state_names == ("0", "1", "2")
    assert mdp.name == "SimpleNamespace"
    # State 2 is only entered by a terminating transition: unreachable.
    assert not is_communicating(mdp)
    pruned = from_gymnasium(fake_env(table, 3, 2, initial=[0.5, 0.5, 0.0]), prune_unreachable=True)
    assert pruned.n_states == 2 and pruned.state_names == ("0", "1")
    np.testing.assert_allclose(pruned.transitions[0, 0], [0.25, 0.75])
    assert is_communicating(pruned)
    assert optimal_gain(pruned) == pytest.approx(optimal_gain(mdp), abs=1e-9)


def test_uniform_restart_without_initial_distribution():
    table = {0: {0: [(1.0, 1, 0.0, False)]}, 1: {0: [(1.0, 1, 1.0, True)]}}
    mdp = from_gymnasium(fake_env(table, 2, 1, wrapped=False), name="tiny")
    np.testing.assert_allclose(mdp.transitions[1, 0], [0.5, 0.5])
    np.testing.assert_allclose(mdp.initial, [0.5, 0.5])
    assert mdp.deterministic_rewards is True and mdp.name == "tiny"


def test_reward_rescaling():
    table = {0: {0: [(0.5, 0, -1.0, False), (0.5, 1, 3.0, False)]},
             1: {0: [(1.0, 0, 1.0, False)]}}  # fmt: skip
    env = fake_env(table, 2, 1)
    with pytest.raises(ValueError, match=r"span \[-1, 3\].*reward_range=\(-1, 3\)"):
        from_gymnasium(env)
    mdp = from_gymnasium(env, reward_range=(-1, 3))
    np.testing.assert_allclose(mdp.rewards, [[0.5], [0.5]])  # (0 + 1) / 2 and 2 / 4
    auto = from_gymnasium(env, reward_range="auto")
    assert auto == mdp
    wide = from_gymnasium(env, reward_range=(-5, 5))
    np.testing.assert_allclose(wide.rewards, [[0.6], [0.6]])
    with pytest.raises(ValueError, match="widen reward_range"):
        from_gymnasium(env, reward_range=(0, 3))
    with pytest.raises(ValueError, match="lo < hi"):
        from_gymnasium(env, reward_range=(3, 3))


@pytest.mark.parametrize(
    ("env", "match"),
    [
        (types.SimpleNamespace(), "no P table"),
        (fake_env({0: {0: [(1.0, 0, 0.0, False)]}}, None, 1), "discrete observation_space"),
        (fake_env({0: {0: [(1.0, 0, 0.0, False)]}}, 2, 1), "no entry for state 1"),
        (fake_env({0: {}}, 1, 1), r"P\[0\] has no entry for action 0"),
        (fake_env({0: {0: [(1.0, 5, 0.0, False)]}}, 1, 1), "next state 5 outside"),
        (fake_env({0: {0: []}}, 1, 1), "lists no outcomes"),
        (fake_env({0: {0: [(0.5, 0, 0.0, False)]}}, 1, 1), r"transitions\[0, 0, :\] sums to 0.5"),
        (fake_env({0: {0: [(1.0, 0, 0.0, True)]}}, 1, 1, initial=[0.0]), "positive sum"),
        (fake_env({0: {0: [(1.0, 0, 0.0, True)]}}, 1, 1, initial=[0.5, 0.5]), "shape"),
    ],
)
def test_errors(env, match):
    with pytest.raises(ValueError, match=match):
        from_gymnasium(env)


@pytest.fixture
def gym():
    gymnasium = pytest.importorskip("gymnasium")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yield gymnasium


def test_frozenlake_slippery(gym):
    env = gym.make("FrozenLake-v1", is_slippery=True)
    mdp = from_gymnasium(env)
    assert mdp.n_states == 16 and mdp.n_actions == 4
    assert mdp.name == "FrozenLake-v1"
    np.testing.assert_allclose(mdp.transitions.sum(axis=2), 1.0, atol=1e-12)
    np.testing.assert_array_equal(mdp.initial, np.eye(16)[0])
    assert mdp.deterministic_rewards is False
    # From 14 moving right: 1/3 each to 15 (goal: reward 1, restart at 0), 10, 14.
    np.testing.assert_allclose(mdp.transitions[14, 2, [0, 10, 14]], [1 / 3, 1 / 3, 1 / 3])
    assert mdp.rewards[14, 2] == pytest.approx(1 / 3)
    # Holes and the goal are only entered by terminal steps, which restart.
    assert not is_communicating(mdp) and diameter(mdp) == np.inf
    pruned = from_gymnasium(env, prune_unreachable=True)
    assert pruned.state_names == ("0", "1", "2", "3", "4", "6", "8", "9", "10", "13", "14")
    assert is_communicating(pruned)
    gain = optimal_gain(mdp)
    assert 0.0 < gain < 1.0
    assert optimal_gain(pruned) == pytest.approx(gain, abs=1e-9)


def test_frozenlake_deterministic_gain_is_one_sixth(gym):
    # Not slippery: the shortest route to the goal takes 6 moves, the 6th pays 1 and
    # restarts at 0, so rho* = 1/6.
    mdp = from_gymnasium(gym.make("FrozenLake-v1", is_slippery=False), prune_unreachable=True)
    assert optimal_gain(mdp) == pytest.approx(1 / 6, abs=1e-10)
    assert is_communicating(mdp)


def test_taxi_needs_and_gets_rescaling(gym):
    env_id = "Taxi-v4" if "Taxi-v4" in gym.registry else "Taxi-v3"
    env = gym.make(env_id)
    with pytest.raises(ValueError, match=r"span \[-10, 20\].*reward_range=\(-10, 20\)"):
        from_gymnasium(env)
    mdp = from_gymnasium(env, reward_range=(-10, 20))
    assert mdp.n_states == 500 and mdp.n_actions == 6
    assert mdp.deterministic_rewards is True  # Taxi's reward is a function of (s, a)
    assert set(np.unique(mdp.rewards).round(12)) == {0.0, round(9 / 30, 12), 1.0}
    np.testing.assert_allclose(mdp.transitions.sum(axis=2), 1.0, atol=1e-12)
    pruned = from_gymnasium(env, reward_range=(-10, 20), prune_unreachable=True)
    assert is_communicating(pruned)
    assert 0.0 < optimal_gain(pruned) < 1.0
