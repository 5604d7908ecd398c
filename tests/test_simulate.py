"""Argument validation of ``actorrl.simulate``: clear errors, nothing run."""

from __future__ import annotations

import numpy as np
import pytest

import actorrl
from actorrl.envs import riverswim

MDP = riverswim(6)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"algorithm": "dist_ucrl"}, "algorithm must be one of 'dist-ucrl'"),
        ({"agents": 0}, "agents must be a positive integer"),
        ({"agents": 2.5}, "agents must be a positive integer"),
        ({"agents": True}, "agents must be a positive integer"),
        ({"horizon": 0}, "horizon must be a finite number >= 1"),
        ({"horizon": float("inf")}, "horizon must be a finite number >= 1"),
        ({"seed": -1}, r"seed must be an integer in \[0, 2\*\*63\)"),
        ({"algorithm": "ucrl2", "agents": 4}, "single-agent"),
        ({"algorithm": "periodic"}, "period must be a positive integer"),
        ({"period": 10}, "period is only used by algorithm='periodic'"),
        ({"engine": "warp"}, "engine must be one of"),
        ({"mode": "mesh"}, "mode must be one of"),
        ({"transport": "pigeon"}, "transport must be one of"),
        ({"checkpoints": 0}, "checkpoints must be a positive integer"),
    ],
)
def test_bad_arguments_are_rejected_with_a_clear_message(kwargs, message):
    with pytest.raises(ValueError, match=message):
        actorrl.simulate(MDP, **kwargs)


def test_a_non_mdp_is_rejected_with_the_fix():
    with pytest.raises(TypeError, match="from_arrays"):
        actorrl.simulate(np.ones((2, 2, 2)))


def test_short_horizons_record_every_step():
    res = actorrl.simulate(MDP, agents=2, horizon=50, seed=0)
    np.testing.assert_array_equal(res.checkpoints, np.arange(1, 51))
