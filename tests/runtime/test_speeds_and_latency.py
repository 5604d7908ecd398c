"""Heterogeneous speeds and latency: the runtime equals a per-step event-driven oracle."""

from __future__ import annotations

import numpy as np
import pytest
from oracles import events

import actorrl
from actorrl.envs import garnet, riverswim
from actorrl.result import checkpoint_times

MDP = riverswim(6)

CASES = [
    ("constant", [1.0, 2.0, 0.5], 0.0, 0.0),
    ("constant", [1.0, 3.0], 0.0, 2.5),
    ("constant", [1.0, 1.0, 1.0, 1.0], 0.0, 7.0),
    ("constant", [1.0, 2.5, 0.7], 0.0, 0.0),  # steps that tie at rational times
    ("constant", [0.3, 1.0, 2.5, 4.0], 0.0, 1.7),
    ("exponential", [1.0, 1.0, 1.0], 0.0, 0.0),
    ("exponential", [0.5, 1.5, 4.0], 0.0, 1.0),
    ("lognormal", [1.0, 1.0, 2.0, 2.0], 0.5, 0.0),
    ("lognormal", [3.0, 1.0], 1.0, 10.0),
]


def _model(kind, speeds, sigma):
    if kind == "lognormal":
        return actorrl.durations.lognormal(sigma, speeds)
    return actorrl.durations.exponential(speeds) if kind == "exponential" else speeds


@pytest.mark.parametrize(("kind", "speeds", "sigma", "latency"), CASES)
def test_runtime_equals_event_oracle(kind, speeds, sigma, latency):
    horizon, seed = 600.0, 5
    res = actorrl.simulate(MDP, agents=len(speeds), horizon=horizon, seed=seed,
                           engine="actors", speeds=_model(kind, speeds, sigma), latency=latency)
    code = actorrl.durations.KINDS[kind]
    ref = events.run(MDP, len(speeds), horizon, seed, code, speeds, sigma,
                     checkpoint_times(horizon, 200), res.optimal_gain, latency=latency)
    assert res.exact_times() == ref.sync_times
    np.testing.assert_array_equal(res.policies, ref.policies)
    np.testing.assert_array_equal(res.triggers, ref.triggers)
    np.testing.assert_array_equal(res.steps, ref.steps)
    np.testing.assert_allclose(res.regret, ref.regret, rtol=0, atol=1e-9)
    assert res.sync_rounds > 5


def test_speed_aware_trigger_and_periodic_equal_the_oracle_at_mixed_speeds():
    mdp, speeds, horizon = garnet(4, 2, 2, seed=3), [1.0, 2.0, 0.5], 500.0
    checkpoints = checkpoint_times(horizon, 200)
    for extra, oracle_extra in [({"trigger": "speed-aware"}, {"speed_aware": True}),
                                ({"trigger": "speed-aware", "speeds": [0.1, 0.2, 0.7]},
                                 {"speed_aware": True, "speeds": [0.1, 0.2, 0.7]}),
                                ({"algorithm": "periodic", "period": 40}, {"period": 40}),
                                ({"algorithm": "mod-ucrl2"}, {"server_trigger": True})]:
        res = actorrl.simulate(mdp, agents=3, horizon=horizon, seed=1, engine="actors",
                               **{"speeds": speeds, "latency": 0.0, **extra})
        ref = events.run(mdp, 3, horizon, 1, 0, oracle_extra.pop("speeds", speeds), 0.0,
                         checkpoints, res.optimal_gain, **oracle_extra)
        assert res.exact_times() == ref.sync_times
        np.testing.assert_array_equal(res.policies, ref.policies)
        np.testing.assert_array_equal(res.triggers, ref.triggers)
        np.testing.assert_allclose(res.regret, ref.regret, rtol=0, atol=1e-9)
        assert res.sync_rounds > 5


def test_mod_ucrl2_equals_the_oracle_with_random_durations():
    mdp, speeds, horizon = riverswim(6), [1.0, 1.0, 2.0], 400.0
    model = actorrl.durations.exponential(speeds)
    res = actorrl.simulate(mdp, algorithm="mod-ucrl2", agents=3, horizon=horizon, seed=8,
                           engine="actors", speeds=model)
    ref = events.run(mdp, 3, horizon, 8, model.kind_code, speeds, 0.0,
                     checkpoint_times(horizon, 200), res.optimal_gain, server_trigger=True)
    assert res.exact_times() == ref.sync_times
    np.testing.assert_array_equal(res.policies, ref.policies)
    np.testing.assert_array_equal(res.triggers, ref.triggers)
    np.testing.assert_allclose(res.regret, ref.regret, rtol=0, atol=1e-9)
    assert res.messages == {"observation": int(res.steps.sum()), "action": int(res.steps.sum())}


def test_step_counts_follow_the_speeds():
    res = actorrl.simulate(MDP, agents=3, horizon=10_000, seed=0, engine="actors",
                           speeds=[1.0, 2.0, 0.5])
    np.testing.assert_array_equal(res.steps, [10_000, 20_000, 5_000])
    random = actorrl.simulate(MDP, agents=2, horizon=20_000, seed=0, engine="actors",
                              speeds=actorrl.durations.lognormal(0.5, [1.0, 2.0]))
    assert random.steps[1] / random.steps[0] == pytest.approx(2.0, rel=0.03)


def test_latency_delays_the_syncs_and_zero_latency_is_the_instant_model():
    base = {"agents": 4, "horizon": 5_000, "seed": 4, "engine": "actors"}
    instant = actorrl.simulate(MDP, **base)
    np.testing.assert_array_equal(actorrl.simulate(MDP, latency=0.0, **base).regret,
                                  instant.regret)
    late = actorrl.simulate(MDP, latency=3.0, **base)
    # Each sync happens `latency` after its trigger: never on a step boundary of the grid.
    assert np.all((late.sync_times[1:] - 3.0) % 1.0 == 0.0)
    assert not np.array_equal(late.sync_times, instant.sync_times)


@pytest.mark.parametrize("extra", [{}, {"latency": 1.5}, {"algorithm": "mod-ucrl2"},
                                   {"trigger": "speed-aware"}])
def test_http_agents_keep_exact_time(extra):
    kwargs = {"agents": 3, "horizon": 300, "seed": 4, "engine": "actors",
              "speeds": [1.0, 2.5, 0.7], **extra}
    queue = actorrl.simulate(MDP, **kwargs)
    http = actorrl.simulate(MDP, transport="http", **kwargs)
    assert http.exact_times() == queue.exact_times() and queue.sync_rounds > 5
    np.testing.assert_array_equal(http.steps, [300, 750, 210])
    np.testing.assert_array_equal(http.policies, queue.policies)
    np.testing.assert_array_equal(http.triggers, queue.triggers)
    np.testing.assert_array_equal(http.regret, queue.regret)
