"""The reference engine: equal to a per-step oracle, deterministic, and as the paper says."""

from __future__ import annotations

import numpy as np
import pytest
from oracles import lockstep

import actorrl
from actorrl.envs import garnet, gridworld, riverswim

RIVERSWIM = riverswim(6)


def _assert_equal_to_oracle(mdp, algorithm, agents, horizon, seed, period=None):
    res = actorrl.simulate(
        mdp, algorithm=algorithm, agents=agents, horizon=horizon, seed=seed, period=period,
        checkpoints=horizon,
    )
    ref = lockstep.run(mdp, algorithm, agents, horizon, seed, period or 0)
    np.testing.assert_array_equal(res.sync_times, ref.sync_times)
    np.testing.assert_array_equal(res.policies, ref.policies)
    np.testing.assert_array_equal(res.triggers, ref.triggers)
    np.testing.assert_array_equal(res.checkpoints, np.arange(1, horizon + 1))
    realized = np.array(ref.realized).T  # (M, T)
    expected_regret = res.optimal_gain * np.arange(1, horizon + 1) - realized
    np.testing.assert_allclose(res.regret, expected_regret, atol=1e-9)
    return res


@pytest.mark.parametrize("agents", [1, 3])
@pytest.mark.parametrize("algorithm", ["dist-ucrl", "mod-ucrl2"])
def test_engine_equals_per_step_oracle_on_riverswim(algorithm, agents):
    res = _assert_equal_to_oracle(RIVERSWIM, algorithm, agents, 400, seed=2)
    assert res.sync_rounds > 5


def test_engine_equals_per_step_oracle_on_a_random_mdp_and_the_periodic_baseline():
    mdp = garnet(4, 3, 2, seed=1)
    _assert_equal_to_oracle(mdp, "dist-ucrl", 4, 300, seed=9)
    res = _assert_equal_to_oracle(mdp, "periodic", 2, 300, seed=9, period=50)
    np.testing.assert_array_equal(res.sync_times, [0, 50, 100, 150, 200, 250])


@pytest.mark.parametrize("mdp", [RIVERSWIM, gridworld(), garnet(5, 3, 3, seed=4)],
                         ids=["riverswim", "gridworld", "garnet"])
def test_single_agent_algorithms_coincide(mdp):
    runs = [actorrl.simulate(mdp, algorithm=a, agents=1, horizon=20_000, seed=5)
            for a in ("dist-ucrl", "mod-ucrl2", "ucrl2")]
    for other in runs[1:]:
        np.testing.assert_array_equal(runs[0].regret, other.regret)
        np.testing.assert_array_equal(runs[0].sync_times, other.sync_times)
        np.testing.assert_array_equal(runs[0].policies, other.policies)


@pytest.mark.parametrize("mdp", [RIVERSWIM, riverswim(12), gridworld(), garnet(6, 2, 3, seed=0)],
                         ids=["riverswim6", "riverswim12", "gridworld", "garnet"])
def test_rounds_never_exceed_theorem_2(mdp):
    for agents in (1, 2, 4, 8, 16):
        for seed in range(3):
            res = actorrl.simulate(mdp, agents=agents, horizon=20_000, seed=seed)
            assert 1 < res.sync_rounds <= res.theorem2_bound()
            assert res.evi_capped == 0


def test_same_arguments_same_result_and_other_seeds_differ():
    a = actorrl.simulate(RIVERSWIM, agents=4, horizon=5_000, seed=11)
    b = actorrl.simulate(RIVERSWIM, agents=4, horizon=5_000, seed=11)
    c = actorrl.simulate(RIVERSWIM, agents=4, horizon=5_000, seed=12)
    for field in ("regret", "pseudo_regret", "sync_times", "policies", "triggers"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    assert a.messages == b.messages
    assert not np.array_equal(a.regret, c.regret)


def _per_agent_regret(agents, seeds=6, horizon=100_000):
    return np.mean([
        actorrl.simulate(RIVERSWIM, agents=agents, horizon=horizon, seed=s).average_regret
        for s in range(seeds)
    ], axis=0)


def test_regret_is_sublinear_and_falls_with_more_agents():
    curves = {m: _per_agent_regret(m) for m in (1, 4, 16)}
    half = len(curves[4]) // 2 - 1
    first_half, second_half = curves[4][half], curves[4][-1] - curves[4][half]
    assert second_half < 0.5 * first_half
    assert curves[1][-1] > curves[4][-1] > curves[16][-1]


def test_accounting_of_messages_and_steps():
    res = actorrl.simulate(RIVERSWIM, agents=4, horizon=3_000, seed=0)
    rounds = res.sync_rounds
    assert res.messages["policy"] == 4 * rounds
    assert res.messages["counts"] == 4 * (rounds - 1)
    assert res.messages["sync_request"] == res.triggers.sum()
    assert res.messages["pause"] == 4 * (rounds - 1)
    np.testing.assert_array_equal(res.steps, [3_000] * 4)
    mod = actorrl.simulate(RIVERSWIM, algorithm="mod-ucrl2", agents=4, horizon=3_000, seed=0)
    assert mod.messages == {"observation": 12_000, "action": 12_000}
    assert mod.triggers.sum() == mod.sync_rounds - 1


def test_checkpoints_span_the_horizon():
    res = actorrl.simulate(RIVERSWIM, agents=2, horizon=100_000, seed=0)
    assert len(res.checkpoints) == 200
    assert res.checkpoints[0] == 500 and res.checkpoints[-1] == 100_000
    assert res.regret.shape == res.pseudo_regret.shape == (2, 200)
    assert np.all(res.rounds_until(res.checkpoints)[1:] >= res.rounds_until(res.checkpoints)[:-1])
    # The pseudo regret is the realized regret's expectation: close over a long run.
    assert abs(res.pseudo_regret[:, -1] - res.regret[:, -1]).max() < 0.05 * 100_000
