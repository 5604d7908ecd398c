"""Runs store their policies compactly, in the smallest integer type of the actions."""

from __future__ import annotations

import numpy as np
import pytest

import actorrl
from actorrl.result import policy_dtype


@pytest.mark.parametrize(("n_actions", "dtype"), [
    (1, np.int8), (2, np.int8), (128, np.int8), (129, np.int16), (32768, np.int16),
    (32769, np.int32), (2**31, np.int32), (2**31 + 1, np.int64),
])
def test_the_policy_dtype_is_the_smallest_that_holds_every_action(n_actions, dtype):
    assert policy_dtype(n_actions) == dtype
    assert np.iinfo(dtype).max >= n_actions - 1


@pytest.mark.parametrize("options", [
    {}, {"engine": "actors"}, {"engine": "actors", "mode": "gossip", "topology": "ring"},
])
def test_every_engine_returns_int8_policies_of_shape_rounds_by_states(options):
    res = actorrl.simulate(actorrl.envs.riverswim(), agents=3, horizon=500, seed=1, **options)
    assert res.policies.dtype == np.int8
    assert res.policies.shape == (res.sync_rounds, 6)
