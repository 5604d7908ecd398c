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
        ({"algorithm": "dist_ucrl"}, "algorithm: unknown algorithm 'dist_ucrl'; allowed: "),
        ({"agents": 0}, "agents: must be a positive integer"),
        ({"agents": 2.5}, "agents: must be a positive integer"),
        ({"agents": True}, "agents: must be a positive integer"),
        ({"horizon": 0}, "horizon: must be a finite number >= 1"),
        ({"horizon": float("inf")}, "horizon: must be a finite number >= 1"),
        ({"seed": -1}, r"seed: must be an integer in \[0, 2\*\*63\)"),
        ({"algorithm": "ucrl2", "agents": 4}, "agents: algorithm 'ucrl2' runs exactly 1 agent"),
        ({"algorithm": "periodic"}, "period: required by algorithm 'periodic'"),
        ({"period": 10}, "period: only used by algorithm 'periodic'"),
        ({"engine": "warp"}, "engine: unknown engine 'warp'; allowed: reference, actors"),
        ({"mode": "mesh"}, "mode: unknown mode"),
        ({"transport": "pigeon"}, "transport: unknown transport"),
        ({"checkpoints": 0}, "checkpoints: must be a positive integer"),
        ({"horizon": True}, "horizon: must be a finite number >= 1"),
        ({"speeds": [1.0, 2.0], "agents": 2},
         r"speeds\[1\]: engine 'reference' steps every agent at speed 1"),
        ({"latency": 1.0}, "latency: engine 'reference' models the instant pause"),
        ({"trigger": "speed-aware"}, "trigger: engine 'reference' runs the paper's trigger only"),
        ({"engine": "actors", "latency": -1.0}, "latency: must be a finite number >= 0"),
        ({"engine": "actors", "latency": float("nan")}, "latency: must be a finite number >= 0"),
        ({"engine": "actors", "speeds": [1.0, 2.0], "agents": 3}, "agents: speeds lists 2 speeds"),
        ({"engine": "actors", "speeds": [1.0, 0.0]},
         r"speeds\[1\]: must be a finite number > 0 \(a speed\), got 0.0"),
        ({"engine": "actors", "speeds": "fast"}, "speeds: must be None, a list"),
        ({"engine": "actors", "trigger": "eager"}, "trigger: unknown trigger 'eager'"),
        ({"engine": "actors", "trigger": "speed-aware", "algorithm": "mod-ucrl2"},
         "trigger: trigger 'speed-aware' is a variant of 'dist-ucrl'"),
        ({"topology": "ring"}, "topology: only used by mode 'gossip'"),
    ],
)
def test_bad_arguments_are_rejected_with_a_clear_message(kwargs, message):
    with pytest.raises(ValueError, match=message):
        actorrl.simulate(MDP, **kwargs)


@pytest.mark.parametrize(
    ("make", "message"),
    [(lambda: actorrl.durations.lognormal(0.0), "speeds.sigma: must be a finite number > 0"),
     (lambda: actorrl.durations.DurationModel("gamma"),
      "speeds.kind: unknown duration kind 'gamma'"),
     (lambda: actorrl.durations.exponential([]), "speeds: must not be empty")],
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


def test_unreachable_states_are_refused_with_the_fix():
    # state 2 is entered by nothing: the start law and every transition avoid it
    p = np.zeros((3, 2, 3))
    p[0, :, 1] = p[1, :, 0] = 1.0
    p[2, :, 0] = 1.0
    mdp = actorrl.envs.from_arrays(p, np.full((3, 2), 0.5), [1.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"not communicating: states 2 are "
                                         r"unreachable from the start distribution.*"
                                         r"prune_unreachable=True"):
        actorrl.simulate(mdp, horizon=10)
    with pytest.raises(ValueError, match="not communicating"):
        actorrl.simulate(mdp, horizon=10, engine="actors")


def test_a_trap_is_refused_naming_the_states_that_cannot_return():
    p = np.zeros((3, 1, 3))
    p[0, 0, 1] = p[1, 0, 2] = p[2, 0, 2] = 1.0  # 0 -> 1 -> 2, and 2 is absorbing
    mdp = actorrl.envs.from_arrays(p, np.zeros((3, 1)), [1.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="no policy leads from states 1, 2 back to the start "
                                         "distribution"):
        actorrl.simulate(mdp, horizon=10)
    named = actorrl.envs.from_arrays(p, np.zeros((3, 1)), [1.0, 0.0, 0.0],
                                     state_names=("start", "ledge", "pit"))
    with pytest.raises(ValueError, match=r"states 1 \('ledge'\), 2 \('pit'\) back"):
        actorrl.simulate(named, horizon=10)


def test_unpruned_frozenlake_is_refused_and_pruned_runs():
    gym = pytest.importorskip("gymnasium")
    env = gym.make("FrozenLake-v1")
    with pytest.raises(ValueError, match=r"'FrozenLake-v1' is not communicating: states 5, 7, "
                                         r"11, 12, 15 are unreachable.*prune_unreachable"):
        actorrl.simulate(actorrl.envs.from_gymnasium(env), horizon=10)
    pruned = actorrl.envs.from_gymnasium(env, prune_unreachable=True)
    assert actorrl.simulate(pruned, horizon=10).horizon == 10


def test_a_long_list_of_unreachable_states_is_cut_short():
    n = 20
    p = np.zeros((n, 1, n))
    p[:, 0, 0] = 1.0  # every state goes to 0, and 0 stays: 1..19 are never entered
    mdp = actorrl.envs.from_arrays(p, np.zeros((n, 1)), np.eye(n)[0])
    with pytest.raises(ValueError, match=r"states 1, 2, 3, 4, 5, 6, 7, 8, \.\.\. \(19 of 20\) "
                                         "are unreachable"):
        actorrl.simulate(mdp, horizon=10)
