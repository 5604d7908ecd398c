"""The actor runtime equals the reference engine where the semantics say it must."""

from __future__ import annotations

import numpy as np
import pytest
from trajectory_support import assert_same_trajectory

import actorrl
from actorrl.envs import gridworld, riverswim

ENVIRONMENTS = {"riverswim6": riverswim(6), "gridworld": gridworld()}


@pytest.mark.parametrize("agents", [1, 4, 16])
@pytest.mark.parametrize("env", list(ENVIRONMENTS))
@pytest.mark.parametrize("algorithm", ["dist-ucrl", "mod-ucrl2"])
def test_actors_equal_reference(algorithm, env, agents):
    mdp = ENVIRONMENTS[env]
    for seed in (0, 1):
        kwargs = {"algorithm": algorithm, "agents": agents, "horizon": 30_000, "seed": seed}
        ref = actorrl.simulate(mdp, engine="reference", **kwargs)
        act = actorrl.simulate(mdp, engine="actors", **kwargs)
        assert_same_trajectory(ref, act)
        assert act.engine == "actors" and act.sync_rounds > 10


@pytest.mark.parametrize(
    ("algorithm", "agents", "extra"),
    [("ucrl2", 1, {}), ("periodic", 4, {"period": 250}), ("periodic", 3, {"period": 1})],
)
def test_other_algorithms_actors_equal_reference(algorithm, agents, extra):
    mdp = ENVIRONMENTS["riverswim6"]
    kwargs = {"algorithm": algorithm, "agents": agents, "horizon": 5_000, "seed": 3, **extra}
    assert_same_trajectory(actorrl.simulate(mdp, **kwargs),
                           actorrl.simulate(mdp, engine="actors", **kwargs))


def test_speed_aware_trigger_equals_paper_rule_at_equal_speeds():
    mdp = ENVIRONMENTS["riverswim6"]
    kwargs = {"agents": 4, "horizon": 10_000, "seed": 2, "engine": "actors"}
    assert_same_trajectory(actorrl.simulate(mdp, **kwargs),
                           actorrl.simulate(mdp, trigger="speed-aware", **kwargs))


def test_bytes_are_the_encoded_sizes_of_the_protocol_messages():
    res = actorrl.simulate(ENVIRONMENTS["riverswim6"], agents=4, horizon=2_000, engine="actors")
    assert set(res.bytes) == set(res.messages)
    for kind, count in res.messages.items():
        assert res.bytes[kind] > 10 * count  # every JSON message is tens of bytes
    assert res.control_messages["advance"] == res.control_messages["progress"]
    assert res.wasted_steps >= 0


def test_a_trigger_on_the_final_step_starts_no_epoch_in_either_engine():
    mdp = ENVIRONMENTS["riverswim6"]
    last = int(actorrl.simulate(mdp, agents=4, horizon=5_000, seed=0).sync_times[10])
    ref = actorrl.simulate(mdp, agents=4, horizon=last, seed=0)
    act = actorrl.simulate(mdp, agents=4, horizon=last, seed=0, engine="actors")
    assert ref.sync_rounds == 10 and ref.sync_times[-1] < last
    assert_same_trajectory(ref, act)


def test_the_event_loop_does_not_change_the_result(monkeypatch):
    mdp = ENVIRONMENTS["riverswim6"]
    kwargs = {"agents": 4, "horizon": 3_000, "seed": 6, "engine": "actors",
              "speeds": actorrl.durations.exponential([1.0, 2.0, 1.0, 0.5])}
    fast = actorrl.simulate(mdp, **kwargs)
    monkeypatch.setitem(__import__("sys").modules, "uvloop", None)  # plain asyncio loop
    plain = actorrl.simulate(mdp, **kwargs)
    assert_same_trajectory(fast, plain)
    assert fast.bytes == plain.bytes


def test_a_fractional_horizon_means_the_same_to_both_engines():
    mdp = ENVIRONMENTS["riverswim6"]
    ref = actorrl.simulate(mdp, agents=3, horizon=1000.9, seed=1)
    act = actorrl.simulate(mdp, agents=3, horizon=1000.9, seed=1, engine="actors")
    assert ref.horizon == act.horizon == 1000.9 and ref.checkpoints[-1] == 1000.9
    assert_same_trajectory(ref, act)
    np.testing.assert_array_equal(ref.steps, [1000] * 3)


@pytest.mark.parametrize("algorithm", ["dist-ucrl", "mod-ucrl2"])
def test_actors_equal_reference_when_undo_buffers_grow(algorithm, monkeypatch):
    """Windows of many more tentative steps than the undo buffer first holds: it grows
    in the middle of windows, and every window's steps still reach the server
    (mod-UCRL2) and the cuts."""
    from actorrl.runtime import agent

    monkeypatch.setattr(agent, "INITIAL_MARKS", 2)
    kwargs = {"algorithm": algorithm, "agents": 4, "horizon": 30_000, "seed": 0}
    ref = actorrl.simulate(riverswim(6), engine="reference", **kwargs)
    assert_same_trajectory(ref, actorrl.simulate(riverswim(6), engine="actors", **kwargs))
