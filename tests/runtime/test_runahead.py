"""Run-ahead: the coordinator's windows and the early-stop hint change how far agents run
ahead, never which steps they keep."""

from __future__ import annotations

import asyncio
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from trajectory_support import assert_same_trajectory

import actorrl
from actorrl.envs import garnet, riverswim
from actorrl.runtime import messages as msg
from actorrl.runtime import simulation
from actorrl.runtime.clock import VirtualClock
from actorrl.runtime.coordinator import Coordinator
from actorrl.runtime.runahead import HINTED_WINDOWS, WINDOWS, StopHint, Windows
from actorrl.runtime.transport.queue import QueueTransport
from actorrl.simulate import plan_run


def test_a_hint_is_unbounded_until_a_trigger_of_its_epoch_is_offered():
    hint = StopHint(latency=3.0)
    assert hint.get(0) == math.inf
    hint.offer(0, 10.0)
    assert hint.get(0) == 13.0
    assert hint.get(1) == math.inf
    hint.offer(0, 12.0)  # a later trigger does not move it
    assert hint.get(0) == 13.0
    hint.offer(0, 4.0)
    assert hint.get(0) == 7.0


def test_a_hint_forgets_an_epoch_once_a_later_one_is_offered():
    hint = StopHint()
    hint.offer(2, 50.0)
    hint.offer(3, 80.0)
    assert hint.get(3) == 80.0
    assert hint.get(2) == math.inf
    hint.offer(2, 1.0)  # an older epoch's trigger is stale
    assert hint.get(3) == 80.0


class RecordingTransport(QueueTransport):
    """The queue transport, keeping every Advance broadcast."""

    def __init__(self, agents: int) -> None:
        super().__init__(agents)
        self.advances: list[msg.Advance] = []

    async def broadcast(self, agents, message) -> None:
        if type(message) is msg.Advance:
            self.advances.append(message)
        await super().broadcast(agents, message)


async def _run(plan, hinted: bool, windows: Windows, transport: QueueTransport):
    """An in-process run of ``plan``, its agents sharing a hint or not."""
    clock, env, grid = VirtualClock(), plan.environment(), plan.grid
    hint = plan.stop_hint() if hinted else None
    actors = [plan.agent(i, env, transport, clock, grid, hint) for i in range(plan.agents)]
    coordinator = plan.coordinator(transport, env=env, windows=windows)
    agents = [asyncio.create_task(actor.run()) for actor in actors]
    log = await simulation.result_or_first_failure(
        asyncio.create_task(coordinator.run()), agents)
    return plan.result(log, transport.accounting, coordinator.server_triggers)


def _same_run(a, b) -> None:
    assert a.exact_times() == b.exact_times()
    assert_same_trajectory(a, b)
    assert a.bytes == b.bytes


SPEEDS = st.sampled_from([
    None, [1.0, 2.0, 0.5], [0.3, 1.0, 2.5, 4.0],
    actorrl.durations.exponential([0.5, 1.5, 4.0]),
    actorrl.durations.lognormal(0.5, [1.0, 1.0, 2.0, 2.0]),
])


@settings(max_examples=25, deadline=None)
@given(speeds=SPEEDS, agents=st.integers(2, 6), latency=st.sampled_from([0.0, 0.5, 3.0]),
       seed=st.integers(0, 2**16), trigger=st.sampled_from(["paper", "speed-aware"]),
       first=st.sampled_from([1.0, 2.0, 8.0]), growth=st.sampled_from([2.0, 4.0]))
def test_the_hint_and_the_windows_change_no_result(speeds, agents, latency, seed, trigger,
                                                    first, growth):
    if speeds is not None and not isinstance(speeds, list):
        agents = len(speeds.speeds)
    elif speeds is not None:
        agents = len(speeds)
    plan = plan_run(riverswim(6), agents=agents, horizon=800, seed=seed, speeds=speeds,
                    latency=latency, trigger=trigger)
    windows = Windows(first, growth)
    plain = simulation.run_event_loop(_run(plan, False, WINDOWS, QueueTransport(agents)))
    unhinted = simulation.run_event_loop(_run(plan, False, windows, QueueTransport(agents)))
    hinted = simulation.run_event_loop(_run(plan, True, windows, QueueTransport(agents)))
    _same_run(plain, unhinted)
    _same_run(unhinted, hinted)
    # the same windows: the hint only stops agents earlier, after the cut
    assert hinted.control_messages == unhinted.control_messages
    assert hinted.wasted_steps <= unhinted.wasted_steps


def test_the_hint_saves_most_of_the_run_ahead_of_a_fleet():
    plan = plan_run(garnet(12, 3, 3, seed=1), agents=16, horizon=5000, seed=0)
    unhinted = simulation.run_event_loop(
        _run(plan, False, HINTED_WINDOWS, QueueTransport(16)))
    hinted = simulation.run_event_loop(_run(plan, True, HINTED_WINDOWS, QueueTransport(16)))
    _same_run(unhinted, hinted)
    assert hinted.wasted_steps < 0.5 * unhinted.wasted_steps


@pytest.mark.parametrize("windows", [WINDOWS, Windows(8.0, 4.0), Windows(1.0, 3.0)])
def test_each_epoch_runs_windows_of_first_times_its_last_length_then_growing(windows):
    plan = plan_run(riverswim(6), agents=4, horizon=3000, seed=2)
    transport = RecordingTransport(4)
    res = simulation.run_event_loop(_run(plan, True, windows, transport))
    syncs = res.sync_times.tolist()  # epoch k starts at sync k (sync 0 at time 0)
    by_epoch: dict[int, list[float]] = {}
    for advance in transport.advances:
        by_epoch.setdefault(advance.epoch, []).append(advance.until)
    checked = 0
    for epoch, ends in by_epoch.items():
        start = syncs[epoch]
        length = max(syncs[epoch] - syncs[epoch - 1], 1.0) if epoch else 1.0
        window = windows.first * length
        expected = [min(3000.0, start + window)]
        for _ in ends[1:]:
            window *= windows.growth
            expected.append(min(3000.0, expected[-1] + window))
        assert ends == expected, epoch
        checked += len(ends) > 1
    assert checked  # some epoch needed more than one window


def test_the_policy_reaches_last_epochs_triggering_agents_first():
    plan = plan_run(riverswim(6), agents=5, horizon=100, seed=0)
    coordinator: Coordinator = plan.coordinator(QueueTransport(5))
    assert coordinator._announcement_order() == [0, 1, 2, 3, 4]
    coordinator.first_triggers = [3, 1]
    assert coordinator._announcement_order() == [3, 1, 0, 2, 4]
    coordinator.everyone = [0, 2, 3, 4]  # agent 1 was lost
    assert coordinator._announcement_order() == [3, 0, 2, 4]
