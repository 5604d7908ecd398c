"""A restarted coordinator takes no answer to an event of the process before it: an agent's
progress that answers an advance sent before the restart (a POST the kill cut off and the
agent retries, or an event it read before the kill) is acknowledged and dropped, so the new
coordinator pairs every answer with the window it asked about. A coordinator restarted
after the Finish events went out runs no window again: it takes the reports acknowledged
before (their agents have exited) and sends the same Finish to the other agents."""

from __future__ import annotations

import asyncio
import contextlib

import aiohttp
import numpy as np
import pytest
from restart_support import Dies, run_fleet, serve
from service_support import AUTH, TOKEN, as_agent, small_plan

import actorrl
import actorrl.service.remote as remote
from actorrl.runtime import messages as msg
from actorrl.runtime.transport.http import HttpAgentTransport
from actorrl.service.server import CoordinatorService
from actorrl.service.store import StateStore
from actorrl.simulate import plan_run


async def events(session, url, service, agent, after=0):
    async with session.get(f"{url}/v1/events?agent={agent}&after={after}&timeout=0",
                           headers=as_agent(service, agent)) as response:
        assert response.status == 200, await response.text()
        return (await response.json())["events"]


async def next_event(session, url, service, agent, after, kind, timeout=10.0):
    """The first event of ``kind`` after ``after`` in the agent's log (None: none within
    ``timeout`` seconds)."""
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout
    while loop.time() < deadline:
        for event in await events(session, url, service, agent, after):
            if event["message"]["type"] == kind:
                return event
        await asyncio.sleep(0.02)
    return None


async def progress(session, url, service, agent, reply_to, epoch, time):
    body = {"agent": agent, "reply_to": reply_to,
            "message": {"type": "Progress", "epoch": epoch, "agent": agent, "time": time}}
    async with session.post(f"{url}/v1/progress", json=body,
                            headers=as_agent(service, agent)) as response:
        assert response.status == 200, await response.text()
        return await response.json()


async def test_a_progress_answering_an_advance_from_before_a_restart_is_dropped(tmp_path):
    """The new coordinator awaits each agent's answer to its own advance: a progress that
    answers the advance of the process before the restart does not stand in for it."""
    state = tmp_path / "state.sqlite"
    plan = small_plan(agents=2)
    first = CoordinatorService(plan, TOKEN, state)
    runner, port = await serve(first)
    url = f"http://127.0.0.1:{port}"
    async with aiohttp.ClientSession() as session:
        for agent in range(2):
            async with session.post(f"{url}/v1/join", json={"agent": agent},
                                    headers=AUTH) as response:
                assert response.status == 200
        old = await next_event(session, url, first, 0, 0, "Advance")
        assert old is not None
        await runner.cleanup()  # the coordinator dies with its first window unanswered

        second = CoordinatorService(plan, TOKEN, state)
        assert second.resume is not None and second.resume["epoch"] == 0
        runner, port = await serve(second, port)
        try:
            windows = [await next_event(session, url, second, agent, 0, "Advance")
                       for agent in range(2)]
            assert all(w is not None and w["seq"] > old["seq"] for w in windows)
            until = windows[0]["message"]["until"]
            assert windows[1]["message"]["until"] == until
            # agent 0's answer to the old window (retried after the kill) is moot
            ack = await progress(session, url, second, 0, old["seq"], 0,
                                 old["message"]["until"])
            assert ack == {"ok": True, "duplicate": True}
            await progress(session, url, second, 1, windows[1]["seq"], 0, until)
            # so the coordinator still awaits agent 0's answer to its window: nothing new
            assert await next_event(session, url, second, 1, windows[1]["seq"], "Advance",
                                    timeout=0.5) is None
            assert await next_event(session, url, second, 1, windows[1]["seq"], "Pause",
                                    timeout=0.1) is None
            ack = await progress(session, url, second, 0, windows[0]["seq"], 0, until)
            assert ack == {"ok": True, "duplicate": False}
            # the round is complete: the next window
            assert await next_event(session, url, second, 1, windows[1]["seq"],
                                    "Advance") is not None
        finally:
            await runner.cleanup()


KILL_EPOCH = 40  # RiverSwim(6), 4 agents, seed 0: epoch 40 ends in its 4th window, at
VICTIM = 0  # agent 0's trigger (t = 159); agents 1 and 2 trigger later in that window
HORIZON = 300


def killed_at_the_victims_progress(service: Dies, message: dict) -> bool:
    """Dies when agent ``VICTIM`` posts its first progress of ``KILL_EPOCH``."""
    return (message.get("type") == "Progress" and message.get("agent") == VICTIM
            and message.get("epoch") == KILL_EPOCH)


def slow_victim() -> type[HttpAgentTransport]:
    """An agent transport with which agent ``VICTIM`` answers each window of ``KILL_EPOCH``
    last (a loaded machine): its ``n``-th progress of the epoch waits until every other
    agent's ``n``-th one has been acknowledged (at most a few seconds)."""
    posted = [0] * 4
    changed = asyncio.Condition()

    class SlowVictim(HttpAgentTransport):
        async def to_coordinator(self, message: msg.AnyMessage, size=None) -> None:
            if type(message) is not msg.Progress or message.epoch != KILL_EPOCH:
                await super().to_coordinator(message, size)
                return
            if self.agent == VICTIM:
                nth = posted[VICTIM] + 1
                async with changed:
                    with contextlib.suppress(TimeoutError):
                        await asyncio.wait_for(changed.wait_for(
                            lambda: min(posted[:VICTIM] + posted[VICTIM + 1:]) >= nth), 5.0)
            await super().to_coordinator(message, size)
            async with changed:
                posted[self.agent] += 1
                changed.notify_all()

    return SlowVictim


@pytest.fixture(scope="module")
def reference():
    return actorrl.simulate(actorrl.envs.riverswim(6), agents=4, horizon=HORIZON, seed=0,
                            engine="actors")


async def test_a_restart_mid_epoch_with_a_slow_agent_is_exact(tmp_path, monkeypatch,
                                                               reference):
    """The coordinator is killed while agent 0's progress of epoch 40 is on the wire, and
    agent 0 is slow afterwards. Its retried progress (answering an advance of the dead
    process) used to be taken as its answer to the restarted coordinator's first window,
    and each later answer as the answer to the window after it: in the window that ends
    the epoch the coordinator read agent 0's answer to the one before, missed its trigger
    at t = 159 and cut at agent 1's (t = 167), agent 0 uploaded 8 steps fewer than that
    cut (within the bound of a resumed epoch), and its upload of epoch 41 was refused:
    'agent 0 completed 8 steps in epoch 41, not 16'. Now the run equals simulate."""
    plan = plan_run(actorrl.envs.riverswim(6), agents=4, horizon=HORIZON, seed=0)
    assert reference.sync_times[KILL_EPOCH:KILL_EPOCH + 2].tolist() == [140.0, 159.0]
    monkeypatch.setattr(remote, "HttpAgentTransport", slow_victim())
    state = tmp_path / "state.sqlite"
    first = Dies(plan, TOKEN, state, kill=killed_at_the_victims_progress)
    second, reports = await run_fleet(first, lambda: CoordinatorService(plan, TOKEN, state))
    assert second.resume is not None and second.resume["epoch"] == KILL_EPOCH
    assert second.resume["cut"] is None  # killed before the epoch's cut
    assert second.error is None, second.error
    result = second.result
    assert result is not None
    assert result.sync_times.tolist() == reference.sync_times.tolist()
    assert result.policies.tolist() == reference.policies.tolist()
    assert [r.steps for r in reports] == reference.steps.tolist()
    assert [r.triggers for r in reports] == reference.triggers.tolist()
    np.testing.assert_allclose([r.regret for r in reports], reference.regret, rtol=0,
                               atol=1e-9)


REPORTED = 2  # the coordinator dies when the third report arrives: two were acknowledged
LATE = 3  # agent 3's Finish is lost on the way: it gets one from the restarted coordinator


def reported(service: Dies) -> list[int]:
    """The agents whose report ``service`` answered."""
    return [m["agent"] for m in service.answered if m.get("type") == "Report"]


def killed_amid_reports(service: Dies, message: dict) -> bool:
    """Dies when a report arrives after ``REPORTED`` were answered (every Finish is out)."""
    return message.get("type") == "Report" and len(reported(service)) == REPORTED


def late_finish(restarted: asyncio.Event) -> type[HttpAgentTransport]:
    """An agent transport with which agent ``LATE`` never gets the first coordinator's
    Finish (the connection drops before it is read): it reads the events again from the
    restarted coordinator."""

    class LateFinish(HttpAgentTransport):
        async def agent_inbox(self, agent: int) -> msg.AnyMessage:
            while True:
                before = self.last_seq
                message = await super().agent_inbox(agent)
                if self.agent != LATE or type(message) is not msg.Finish \
                        or restarted.is_set():
                    return message
                await restarted.wait()
                self.last_seq = before  # not seen: the socket dropped, read again

    return LateFinish


async def test_a_restart_after_the_finish_completes_the_run_without_its_reported_agents(
        tmp_path, monkeypatch, reference):
    """The coordinator is killed after the Finish events went out, with two reports
    acknowledged (their agents have exited), a third on the wire and agent 3 not having
    read its Finish. The restarted coordinator used to run the last epoch's windows again
    and wait for the exited agents until the agent timeout declared them lost. Now it
    runs no window: it takes the stored reports, sends the same Finish to the others, and
    the run equals simulate."""
    plan = plan_run(actorrl.envs.riverswim(6), agents=4, horizon=HORIZON, seed=0)
    restarted = asyncio.Event()
    monkeypatch.setattr(remote, "HttpAgentTransport", late_finish(restarted))
    state = tmp_path / "state.sqlite"
    first = Dies(plan, TOKEN, state, kill=killed_amid_reports)
    refused: list = []

    async def post_a_wrong_report(second, session, url) -> None:
        # a wrong report for agent 3, answering the Finish of the first process, is refused
        wrong = {"agent": LATE, "reply_to": 1, "message": {
            "type": "Report", "agent": LATE, "steps": int(reference.steps[LATE]) - 1,
            "triggers": 0, "wasted_steps": 0, "regret": [0.0] * len(plan.checkpoints),
            "pseudo_regret": [0.0] * len(plan.checkpoints)}}
        async with session.post(f"{url}/v1/report", json=wrong,
                                headers=as_agent(second, LATE)) as response:
            refused.extend([response.status, await response.text()])
        restarted.set()

    second, reports = await run_fleet(
        first, lambda: CoordinatorService(plan, TOKEN, state, agent_timeout=20.0),
        started=post_a_wrong_report)
    assert second.error is None, second.error
    assert second.coordinator.log.lost == []
    result = second.result
    assert result is not None
    assert [r.agent for r in second.coordinator.log.reports] == [0, 1, 2, 3]
    assert result.sync_times.tolist() == reference.sync_times.tolist()
    assert result.policies.tolist() == reference.policies.tolist()
    assert result.steps.tolist() == reference.steps.tolist()
    assert result.triggers.tolist() == reference.triggers.tolist()
    np.testing.assert_allclose(result.regret, reference.regret, rtol=0, atol=1e-9)
    assert [r.steps for r in reports] == reference.steps.tolist()
    assert [r.triggers for r in reports] == reference.triggers.tolist()
    np.testing.assert_allclose([r.regret for r in reports], reference.regret, rtol=0,
                               atol=1e-9)
    assert refused[0] == 409 and "steps by the end of the run" in refused[1], refused
    # no window ran again: the restarted coordinator sent a Finish (the same stops) to the
    # agents without an acknowledged report, and nothing else that asks for an answer
    asked = {agent: [g.kind for g in second.grants.events[agent].values()]
             for agent in range(4)}
    assert len(reported(first)) == REPORTED and LATE not in reported(first)
    assert asked == {agent: [] if agent in reported(first) else [msg.Finish]
                     for agent in range(4)}, asked
    # nothing acknowledged is lost: every report and the last snapshot are in the file
    store = StateStore(state)
    try:
        assert store.reports() == sorted(reports, key=lambda r: r.agent)
        assert store.snapshot(6, 2)["total"] == reference.sync_samples[-1]
    finally:
        store.close()


def test_a_state_file_without_the_end_tables_loads(tmp_path):
    """A state file of an earlier version (no ``ends`` or ``reports`` table) loads: it has
    no end stored, and a coordinator restarted on it resumes its snapshot as before."""
    state = tmp_path / "state.sqlite"
    plan = small_plan(agents=2)
    store = StateStore(state)
    store.save_snapshot(3, 0, np.zeros((6, 2, 6), dtype=np.int64), np.zeros((6, 2)),
                        {"times": [0.0, 1.0, 2.0, 3.0], "samples": [0] * 4,
                         "policies": [[0] * 6] * 4, "evi_iterations": [1] * 4, "lost": [],
                         "everyone": [0, 1]})
    store.db.execute("DROP TABLE ends")
    store.db.execute("DROP TABLE reports")
    store.close()
    service = CoordinatorService(plan, TOKEN, state)
    assert service.store is not None
    try:
        assert service.resume is not None and service.resume["epoch"] == 3
        assert service.resume["end"] is None and service.resume["reports"] == []
        assert service.store.reports() == [] and service.store.end(3) is None
    finally:
        service.store.close()
