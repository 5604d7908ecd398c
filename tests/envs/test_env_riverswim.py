"""riverswim(): the documented parameters (Osband et al. 2013) entry by entry."""

from __future__ import annotations

import numpy as np
import pytest

from actorrl.envs import riverswim
from actorrl.solve import is_communicating

LEFT, RIGHT = 0, 1


def test_default_riverswim_entries():
    mdp = riverswim()
    assert mdp.n_states == 6 and mdp.n_actions == 2
    assert mdp.action_names == ("left", "right")
    assert mdp.name == "riverswim6"
    p = mdp.transitions
    expected = np.zeros((6, 2, 6))
    for s in range(6):
        expected[s, LEFT, max(s - 1, 0)] = 1.0
    expected[0, RIGHT, [0, 1]] = [0.4, 0.6]
    for s in range(1, 5):
        expected[s, RIGHT, [s - 1, s, s + 1]] = [0.05, 0.6, 0.35]
    expected[5, RIGHT, [4, 5]] = [0.4, 0.6]
    np.testing.assert_allclose(p, expected, atol=1e-15)
    np.testing.assert_allclose(p.sum(axis=2), 1.0, atol=1e-12)
    r = np.zeros((6, 2))
    r[0, LEFT], r[5, RIGHT] = 0.005, 1.0
    np.testing.assert_array_equal(mdp.rewards, r)
    np.testing.assert_array_equal(mdp.initial, [1, 0, 0, 0, 0, 0])
    assert mdp.deterministic_rewards is False
    assert is_communicating(mdp)


def test_riverswim12_and_parameters():
    mdp = riverswim(
        12,
        p_right=0.3,
        p_stay=0.6,
        p_left=0.1,
        p_right_start=0.7,
        p_stay_end=0.5,
        r_left=0.01,
        r_right=0.9,
        deterministic_rewards=True,
        name="river",
    )
    assert mdp.n_states == 12 and mdp.name == "river"
    assert mdp.transitions[5, RIGHT, [4, 5, 6]].tolist() == [0.1, 0.6, 0.3]
    assert mdp.transitions[0, RIGHT, [0, 1]].tolist() == pytest.approx([0.3, 0.7])
    assert mdp.transitions[11, RIGHT, [10, 11]].tolist() == [0.5, 0.5]
    assert mdp.rewards[0, LEFT] == 0.01 and mdp.rewards[11, RIGHT] == 0.9
    assert mdp.deterministic_rewards is True
    assert riverswim(12).name == "riverswim12"


def test_two_states():
    mdp = riverswim(2)
    np.testing.assert_allclose(mdp.transitions[:, RIGHT], [[0.4, 0.6], [0.4, 0.6]])
    np.testing.assert_array_equal(mdp.transitions[:, LEFT], [[1, 0], [1, 0]])


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"n_states": 1}, "integer >= 2"),
        ({"n_states": 3.0}, "integer >= 2"),
        ({"n_states": True}, "integer >= 2"),
        ({"p_right": 0.5}, "must equal 1"),
        ({"p_left": -0.05, "p_stay": 0.7}, "p_left .* probability"),
        ({"p_right_start": 1.5}, "p_right_start"),
        ({"p_stay_end": -0.1}, "p_stay_end"),
        ({"r_right": 2.0}, r"r_right .* \[0, 1\]"),
        ({"r_left": -0.1}, "r_left"),
    ],
)
def test_invalid_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        riverswim(**kwargs)
