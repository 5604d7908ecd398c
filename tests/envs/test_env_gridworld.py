"""gridworld(): the four-room 7x7 grid of docs/environments.md."""

from __future__ import annotations

import numpy as np
import pytest

from actorrl.envs import FOUR_ROOMS, GridWorldMDP, gridworld
from actorrl.solve import is_communicating

UP, DOWN, LEFT, RIGHT = range(4)

EXPECTED_CELLS = [
    (1, 1), (1, 2), (1, 3), (1, 4), (1, 5),
    (2, 1), (2, 2), (2, 4), (2, 5),
    (3, 1), (3, 4),
    (4, 1), (4, 2), (4, 3), (4, 4), (4, 5),
    (5, 1), (5, 2), (5, 4), (5, 5),
]  # fmt: skip

EXPECTED_MAP = "\n".join(
    ["#######", "#.....#", "#..#..#", "#.##.##", "#.....#", "#..#.G#", "#######"]
)


def test_layout_matches_design():
    # Border walls, wall cross through row 3 and column 3, doorways (3,1) (3,4) (1,3) (4,3).
    for i in range(7):
        for j in range(7):
            wall = i in (0, 6) or j in (0, 6) or i == 3 or j == 3
            door = (i, j) in {(3, 1), (3, 4), (1, 3), (4, 3)}
            assert (FOUR_ROOMS[i][j] == "#") == (wall and not door), (i, j)
    assert FOUR_ROOMS[5][5] == "G"


def test_structure_and_numbering():
    mdp = gridworld()
    assert isinstance(mdp, GridWorldMDP)
    assert mdp.n_states == 20 and mdp.n_actions == 4
    assert mdp.action_names == ("up", "down", "left", "right")
    assert list(mdp.cells) == EXPECTED_CELLS
    assert mdp.goal == 19 and mdp.cells[mdp.goal] == (5, 5)
    assert mdp.state_names[0] == "(1,1)" and mdp.state_names[19] == "(5,5)"
    assert mdp.state_of(4, 3) == 13
    with pytest.raises(ValueError, match="not a free cell"):
        mdp.state_of(3, 3)
    np.testing.assert_allclose(mdp.transitions.sum(axis=2), 1.0, atol=1e-12)
    assert (mdp.transitions >= 0).all()
    assert is_communicating(mdp)


def test_moves_slips_and_walls():
    p = gridworld().transitions
    s = 0  # (1, 1): walls above and to the left
    # up: intended 0.7 into the wall, left slip 0.1 into the wall, stay 0.1 -> stay 0.9.
    assert p[s, UP, s] == pytest.approx(0.9)
    assert p[s, UP, 1] == pytest.approx(0.1)  # right slip to (1, 2)
    # down: (2, 1) w.p. 0.7, right slip (1, 2) 0.1, left slip wall + stay -> 0.2.
    assert p[s, DOWN, 5] == pytest.approx(0.7)
    assert p[s, DOWN, 1] == pytest.approx(0.1)
    assert p[s, DOWN, s] == pytest.approx(0.2)
    # Doorway (3, 1), state 9: up -> (2, 1), down -> (4, 1); left/right are walls.
    assert p[9, UP, 5] == pytest.approx(0.7) and p[9, UP, 9] == pytest.approx(0.3)
    assert p[9, DOWN, 11] == pytest.approx(0.7) and p[9, DOWN, 9] == pytest.approx(0.3)
    assert p[9, LEFT, 5] == pytest.approx(0.1) and p[9, LEFT, 11] == pytest.approx(0.1)
    assert p[9, LEFT, 9] == pytest.approx(0.8)
    # Doorway (1, 3), state 2: right -> (1, 4), left -> (1, 2), up/down walls.
    assert p[2, RIGHT, 3] == pytest.approx(0.7) and p[2, RIGHT, 2] == pytest.approx(0.3)
    # (4, 2) state 12, right -> doorway (4, 3) state 13; up slip is wall (3, 2); down (5, 2).
    assert p[12, RIGHT, 13] == pytest.approx(0.7)
    assert p[12, RIGHT, 17] == pytest.approx(0.1)
    assert p[12, RIGHT, 12] == pytest.approx(0.2)
    assert np.count_nonzero(p[12, RIGHT]) == 3


def test_goal_restarts_uniformly_and_pays():
    mdp = gridworld()
    restart = np.full(20, 1 / 19)
    restart[19] = 0.0
    for a in range(4):
        np.testing.assert_allclose(mdp.transitions[19, a], restart, atol=1e-15)
    expected = np.zeros((20, 4))
    expected[19] = 1.0
    np.testing.assert_array_equal(mdp.rewards, expected)
    np.testing.assert_allclose(mdp.initial, restart, atol=1e-15)
    assert not (mdp.transitions[:19, :, 19] == 0).all()  # the goal is reachable


def test_render():
    mdp = gridworld()
    assert mdp.render() == EXPECTED_MAP
    policy = np.full(20, RIGHT)
    policy[0] = UP
    lines = mdp.render(policy).splitlines()
    assert lines[1] == "#^>>>>#"
    assert lines[5] == "#>>#>G#"


def test_slip_parameter():
    p = gridworld(slip=0.0).transitions
    assert p[0, DOWN, 5] == 1.0 and p[0, UP, 0] == 1.0
    p = gridworld(slip=1 / 3).transitions
    assert p[6, DOWN, 6] == pytest.approx(2 / 3)  # (2, 2): down into wall, right into wall
    for slip in (-0.1, 0.34):
        with pytest.raises(ValueError, match=r"slip .* \[0, 1/3\]"):
            gridworld(slip=slip)


def test_custom_layout():
    mdp = gridworld(layout=["#####", "#..G#", "#####"], name="corridor")
    assert mdp.n_states == 3 and mdp.goal == 2 and mdp.name == "corridor"
    assert mdp.transitions[0, RIGHT, 1] == pytest.approx(0.7)
    assert mdp.transitions[2, UP].tolist() == [0.5, 0.5, 0.0]
    assert mdp.render() == "#####\n#..G#\n#####"


@pytest.mark.parametrize(
    ("layout", "match"),
    [
        (["###", "#.#", "##"], "equal-length"),
        ([], "non-empty"),
        ("#.G#", "equal-length"),
        (["####", "#..#", "####"], "exactly one goal"),
        (["####", "#GG#", "####"], "exactly one goal"),
        (["###", "#G#", "###"], "besides the goal"),
        (["####", "#.x#", "####"], "'x'"),
        ([".###", "#.G#", "####"], "border"),
    ],
)
def test_bad_layouts(layout, match):
    with pytest.raises(ValueError, match=match):
        gridworld(layout=layout)
