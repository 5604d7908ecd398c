"""check_mdp(): the check_env-style validator."""

from __future__ import annotations

import types
import warnings

import numpy as np
import pytest

from actorrl.envs import MDPWarning, TabularMDP, check_mdp, gridworld, riverswim


def ring(n: int = 3):
    p = np.zeros((n, 1, n))
    p[np.arange(n), 0, (np.arange(n) + 1) % n] = 1.0
    r = np.linspace(0, 1, n)[:, None]
    return p, r


def test_accepts_many_forms():
    p, r = ring()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        mdp = check_mdp((p, r))
        assert isinstance(mdp, TabularMDP)
        assert check_mdp((p, r, [1.0, 0.0, 0.0])).initial.tolist() == [1.0, 0.0, 0.0]
        assert check_mdp({"transitions": p, "rewards": r, "name": "ring"}).name == "ring"
        duck = types.SimpleNamespace(transitions=p, rewards=r, deterministic_rewards=True)
        assert check_mdp(duck).deterministic_rewards is True
        assert check_mdp(mdp) == mdp
        grid = check_mdp(gridworld())
        assert grid == gridworld()
        assert check_mdp(riverswim()) == riverswim()


def test_toy_text_env():
    table = {0: {0: [(1.0, 1, 0.0, False)]}, 1: {0: [(1.0, 0, 1.0, False)]}}
    env = types.SimpleNamespace(
        P=table,
        observation_space=types.SimpleNamespace(n=2),
        action_space=types.SimpleNamespace(n=1),
    )
    assert check_mdp(env).n_states == 2


def test_invalid_arrays_raise():
    p, r = ring()
    with pytest.raises(ValueError, match=r"rewards\[0, 0\] = 2.0 is outside"):
        check_mdp((p, r + 2.0))
    with pytest.raises(ValueError, match="'transitions' and 'rewards' keys"):
        check_mdp({"transitions": p})
    with pytest.raises(ValueError, match="cannot read an MDP from int"):
        check_mdp(3)


def test_communicating_required_by_default():
    p = np.array([[[1.0, 0.0]], [[0.0, 1.0]]])
    with pytest.raises(ValueError, match=r"not communicating: state 0 .* cannot reach state 1"):
        check_mdp((p, [[0.0], [1.0]]))
    with pytest.warns(MDPWarning, match=r"states \[1\] are unreachable"):
        mdp = check_mdp((p, [[0.0], [1.0]], [1.0, 0.0]), communicating=False)
    assert mdp.n_states == 2


def test_warnings():
    p, _ = ring()
    with pytest.warns(MDPWarning, match="every mean reward equals 0.5"):
        check_mdp((p, np.full((3, 1), 0.5)))
