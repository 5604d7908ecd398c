"""An actor run (in process or over loopback HTTP): its tasks end together, or fail
together."""

from __future__ import annotations

import threading

import pytest

import actorrl
from actorrl.envs import riverswim
from actorrl.runtime.agent import AgentCore
from actorrl.runtime.coordinator import Coordinator


def _in_thread(run, timeout: float):
    """``run()``'s result or exception, or TimeoutError if it is still running after
    ``timeout`` seconds (a daemon thread: a hung run does not hold the test process)."""
    outcome: dict = {}

    def target():
        try:
            outcome["result"] = run()
        except BaseException as error:  # handed to the test
            outcome["error"] = error

    thread = threading.Thread(target=target, daemon=True)
    thread.start()
    thread.join(timeout)
    if thread.is_alive():
        raise TimeoutError(f"the run did not end within {timeout} s")
    if "error" in outcome:
        raise outcome["error"]
    return outcome["result"]


@pytest.mark.parametrize("transport", ["queue", "http"])
def test_an_agent_that_fails_fails_the_run_instead_of_leaving_it_waiting(monkeypatch,
                                                                          transport):
    original = AgentCore.begin_epoch

    def failing(self, epoch, *args, **kwargs):
        if self.index == 2 and epoch == 3:
            raise RuntimeError("agent 2 broke in epoch 3")
        return original(self, epoch, *args, **kwargs)

    monkeypatch.setattr(AgentCore, "begin_epoch", failing)
    with pytest.raises(RuntimeError, match="agent 2 broke in epoch 3"):
        _in_thread(lambda: actorrl.simulate(riverswim(6), agents=4, horizon=2000, seed=0,
                                            engine="actors", transport=transport),
                   timeout=60)


@pytest.mark.parametrize("transport", ["queue", "http"])
def test_a_coordinator_that_fails_fails_the_run_instead_of_leaving_agents_waiting(
        monkeypatch, transport):
    original = Coordinator._synchronize

    async def failing(self, ticks):
        if len(self.log.times) == 3:
            raise RuntimeError("the coordinator broke at its fourth sync")
        return await original(self, ticks)

    monkeypatch.setattr(Coordinator, "_synchronize", failing)
    with pytest.raises(RuntimeError, match="broke at its fourth sync"):
        _in_thread(lambda: actorrl.simulate(riverswim(6), agents=3, horizon=2000, seed=0,
                                            engine="actors", transport=transport),
                   timeout=60)


def test_a_run_whose_tasks_all_end_returns_the_coordinators_result():
    res = _in_thread(lambda: actorrl.simulate(riverswim(6), agents=4, horizon=500, seed=1,
                                              engine="actors"), timeout=60)
    reference = actorrl.simulate(riverswim(6), agents=4, horizon=500, seed=1,
                                 engine="reference")
    assert res.sync_rounds == reference.sync_rounds
    assert (res.steps == 500).all()
