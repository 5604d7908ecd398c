"""A run's plan holds the MDP's laws as nested lists, equal to ``tolist()``."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from actorrl.envs import garnet, gridworld, riverswim
from actorrl.runtime.messages import _encoder
from actorrl.runtime.plan import nested_laws


@settings(max_examples=40, deadline=None)
@given(mdp=st.sampled_from([riverswim(6), gridworld(), garnet(30, 3, 2, seed=1)]))
def test_nested_laws_equal_tolist_and_encode_the_same(mdp):
    laws = nested_laws(mdp.transitions)
    assert laws == mdp.transitions.tolist()
    assert _encoder.encode(laws) == _encoder.encode(mdp.transitions.tolist())


def test_the_zeros_of_the_laws_are_one_object():
    laws = nested_laws(garnet(50, 2, 2, seed=3).transitions)
    zeros = {id(x) for row in laws for law in row for x in law if x == 0.0}
    assert len(zeros) == 1
    assert np.count_nonzero(np.array(laws)) == 50 * 2 * 2
