"""Step bounds: exact counts of an agent's steps by a time, against the agent itself."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from actorrl import durations
from actorrl.envs import riverswim
from actorrl.service import bounds
from actorrl.service.bounds import StepBound
from actorrl.simulate import plan_run


def agent_times(plan, index, until):
    """The completion times of agent ``index``'s steps by ``until``, by the agent's core."""
    from actorrl.runtime.agent import AgentCore

    core = AgentCore(index, plan.environment(), plan.seed, plan.duration_kind,
                     plan.speeds[index], plan.sigma, 0, 1, plan.checkpoint_ticks(),
                     report_steps=True, grid=plan.grid)
    core.advance(plan.grid.floor(until))
    return np.asarray(core.progress().times)


@pytest.mark.parametrize("model", [durations.constant([1.0, 0.7]),
                                   durations.exponential([1.0, 1.9]),
                                   durations.lognormal(0.8, [0.5, 1.3])],
                         ids=["constant", "exponential", "lognormal"])
def test_steps_by_matches_the_agents_own_steps(model, monkeypatch):
    monkeypatch.setattr(bounds, "MARK_EVERY", 7)  # many marks: every walk path is taken
    plan = plan_run(riverswim(6), agents=2, horizon=300.0, seed=3, speeds=model)
    for index in range(2):
        times = agent_times(plan, index, plan.horizon)
        bound = StepBound(plan.duration_kind, plan.speeds[index], plan.sigma, plan.seed,
                          index, plan.horizon, plan.grid)
        probes = [0.0, 1e-9, *times[:40], *(times[:40] + 1e-9), *(times[:40] - 1e-9),
                  *np.linspace(0, plan.horizon, 57), plan.horizon, 1e9, -1.0]
        for t in probes:
            expected = int(np.searchsorted(times, min(t, plan.horizon), side="right"))
            assert bound.steps_by(t) == expected, t
            strict = 0 if t <= 0 else int(np.searchsorted(times, min(t, plan.horizon),
                                                          side="left"))
            assert bound.steps_by(t, strict=True) == strict, t
        assert bound.times(1, len(times)).tolist() == times.tolist()
        assert bound.time_of(0) == 0.0 and bound.time_of(5) == times[4]


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 200), st.integers(0, 200))
def test_times_of_any_range_are_the_walked_ones(first, count):
    bound = StepBound(durations.KINDS["exponential"], 1.5, 0.0, 11, 0, 1e6)
    everything = bound.times(1, first + count)
    assert bound.times(first, first + count).tolist() == everything[first - 1:].tolist()
