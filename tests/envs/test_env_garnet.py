"""garnet(): seeded, communicating random MDPs."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from actorrl.envs import garnet
from actorrl.solve import is_communicating


def test_seeded_determinism():
    a = garnet(10, 3, 4, seed=7)
    b = garnet(10, 3, 4, seed=7)
    assert a == b
    np.testing.assert_array_equal(a.transitions, b.transitions)
    assert a.name == "garnet(10,3,4,seed=7)"


def test_distinct_seeds_differ():
    mdps = [garnet(6, 2, 3, seed=s) for s in range(20)]
    for i in range(len(mdps)):
        for j in range(i):
            assert not np.array_equal(mdps[i].transitions, mdps[j].transitions)
            assert not np.array_equal(mdps[i].rewards, mdps[j].rewards)


@settings(max_examples=60, deadline=None)
@given(
    s=st.integers(1, 8),
    a=st.integers(1, 4),
    b=st.integers(1, 8),
    seed=st.integers(0, 2**63),
)
def test_always_communicating_with_branching_successors(s, a, b, seed):
    b = min(b, s)
    if a == 1 and b == 1 and s > 4:
        b = 2  # a single random permutation cycle is too rare to hit reliably
    mdp = garnet(s, a, b, seed)
    assert is_communicating(mdp)
    assert mdp.n_states == s and mdp.n_actions == a
    assert (np.count_nonzero(mdp.transitions, axis=2) == b).all()
    np.testing.assert_allclose(mdp.transitions.sum(axis=2), 1.0, atol=1e-12)
    assert ((mdp.rewards >= 0) & (mdp.rewards <= 1)).all()
    np.testing.assert_allclose(mdp.initial, 1 / s)


def test_flags_and_name():
    mdp = garnet(4, 2, 2, seed=1, deterministic_rewards=True, name="g")
    assert mdp.deterministic_rewards and mdp.name == "g"


def test_gives_up_with_a_clear_error():
    with pytest.raises(ValueError, match=r"no communicating Garnet MDP .* in 3 attempts"):
        garnet(40, 1, 1, seed=0, max_attempts=3)


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((0, 2, 1, 0), "n_states"),
        ((3, 0, 1, 0), "n_actions"),
        ((3, 2, 0, 0), "branching"),
        ((3, 2, 4, 0), "cannot exceed n_states"),
        ((3, 2, 2, -1), "seed"),
        ((3, 2, 2, 1.5), "seed"),
        ((3.0, 2, 2, 1), "n_states"),
    ],
)
def test_invalid_arguments(args, match):
    with pytest.raises(ValueError, match=match):
        garnet(*args)
