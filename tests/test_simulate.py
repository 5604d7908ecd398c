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
        ({"horizon": True}, "horizon must be a finite number >= 1"),
        ({"speeds": [1.0, 2.0], "agents": 2}, "engine='reference' models unit speeds"),
        ({"latency": 1.0}, "engine='reference' models unit speeds"),
        ({"trigger": "speed-aware"}, "engine='reference' models unit speeds"),
        ({"engine": "actors", "latency": -1.0}, "latency must be a finite number >= 0"),
        ({"engine": "actors", "latency": float("nan")}, "latency must be a finite number >= 0"),
        ({"engine": "actors", "speeds": [1.0, 2.0], "agents": 3}, "speeds lists 2 agents"),
        ({"engine": "actors", "speeds": [1.0, 0.0]}, r"speeds\[1\] = 0.0"),
        ({"engine": "actors", "speeds": "fast"}, "speeds must be None, a list"),
        ({"engine": "actors", "trigger": "eager"}, "trigger must be one of"),
        ({"engine": "actors", "trigger": "speed-aware", "algorithm": "mod-ucrl2"},
         "variant of 'dist-ucrl'"),
        ({"topology": "ring"}, "only used by mode='gossip'"),
    ],
)
def test_bad_arguments_are_rejected_with_a_clear_message(kwargs, message):
    with pytest.raises(ValueError, match=message):
        actorrl.simulate(MDP, **kwargs)


@pytest.mark.parametrize(
    ("make", "message"),
    [(lambda: actorrl.durations.lognormal(0.0), "sigma > 0"),
     (lambda: actorrl.durations.DurationModel("gamma"), "duration kind must be one of"),
     (lambda: actorrl.durations.exponential([]), "speeds is empty")],
)
def test_bad_duration_models_are_rejected(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_a_non_mdp_is_rejected_with_the_fix():
    with pytest.raises(TypeError, match="from_arrays"):
        actorrl.simulate(np.ones((2, 2, 2)))


def test_short_horizons_record_every_step():
    res = actorrl.simulate(MDP, agents=2, horizon=50, seed=0)
    np.testing.assert_array_equal(res.checkpoints, np.arange(1, 51))
