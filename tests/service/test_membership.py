"""Membership: per-agent keys, slots held by live processes, and the exact takeover of an
agent whose process died (in-process agents over real HTTP on loopback)."""

from __future__ import annotations

import asyncio

import aiohttp
import numpy as np
import pytest
from aiohttp import web
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from service_support import AUTH, TOKEN, small_plan

import actorrl
from actorrl.runtime import messages as msg
from actorrl.runtime.transport.http import ApiError, HttpAgentTransport
from actorrl.service.remote import run_agent
from actorrl.service.server import CoordinatorService


async def serve(service: CoordinatorService) -> tuple[web.AppRunner, str]:
    runner = web.AppRunner(service.app(), access_log=None)
    await runner.setup()
    site = web.TCPSite(runner, "127.0.0.1", 0)
    await site.start()
    return runner, f"http://127.0.0.1:{site._server.sockets[0].getsockname()[1]}"


class Died(Exception):
    """The agent process 'dies' (its task ends, its connections close)."""


def dying_after(kind: type, nth: int):
    """An agent transport whose process dies right before its ``nth`` POST of ``kind``."""

    class Dying(HttpAgentTransport):
        sent = 0

        async def to_coordinator(self, message: msg.Message, size=None) -> None:
            if type(message) is kind:
                Dying.sent += 1
                if Dying.sent >= nth:
                    raise Died
            await super().to_coordinator(message, size)

    return Dying


async def fleet_with_a_takeover(plan, victim: int, kind: type, nth: int, monkeypatch):
    """Run ``plan`` over HTTP, each agent a client of its own (as processes are); agent
    ``victim``'s process dies before its ``nth`` POST of ``kind`` and a new process takes its
    slot over. Returns the service and whether the victim died before the run ended."""
    import actorrl.service.remote as remote

    service = CoordinatorService(plan, TOKEN, hold_seconds=0.05)
    runner, url = await serve(service)
    try:
        tasks = {}
        for i in range(plan.agents):
            if i == victim:
                monkeypatch.setattr(remote, "HttpAgentTransport", dying_after(kind, nth))
            tasks[i] = asyncio.create_task(run_agent(url, TOKEN, agent=i))
            await asyncio.sleep(0.01)  # it has built its transport and joined
            monkeypatch.setattr(remote, "HttpAgentTransport", HttpAgentTransport)
        died = False
        try:
            await tasks[victim]
        except Died:
            died = True  # its session is closed: the coordinator sees its socket go
        if died:
            await asyncio.sleep(0.1)  # silent for longer than the hold
            await run_agent(url, TOKEN, agent=victim)
        await asyncio.gather(*(t for i, t in tasks.items() if i != victim))
        await asyncio.wait_for(service.done.wait(), 60)
    finally:
        await runner.cleanup()
    assert service.error is None, service.error
    return service, died


def assert_same_run(got, want):
    np.testing.assert_array_equal(got.sync_times, want.sync_times)
    np.testing.assert_array_equal(got.policies, want.policies)
    np.testing.assert_array_equal(got.steps, want.steps)
    np.testing.assert_array_equal(got.triggers, want.triggers)
    np.testing.assert_array_equal(got.regret, want.regret)
    np.testing.assert_array_equal(got.pseudo_regret, want.pseudo_regret)
    assert got.messages == want.messages


@settings(max_examples=10, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(kind=st.sampled_from([msg.Progress, msg.SyncRequest, msg.Counts, msg.Report]),
       nth=st.integers(1, 6), victim=st.integers(0, 2),
       algorithm=st.sampled_from(["dist-ucrl", "mod-ucrl2", "periodic"]))
def test_a_takeover_continues_the_dead_agents_trajectory_exactly(kind, nth, victim, algorithm,
                                                                 monkeypatch):
    """Whenever the process dies (mid-window, after its trigger, between its request and its
    upload, right after an upload, before its report), its replacement ends the run exactly
    as an uninterrupted one."""
    assume(not (algorithm == "periodic" and kind is msg.Progress))  # it never posts these
    assume(not (algorithm == "mod-ucrl2" and kind is msg.SyncRequest))  # the server triggers
    if kind is msg.Report:
        nth = 1
    kwargs = {"algorithm": algorithm, "agents": 3, "horizon": 600}
    if algorithm == "periodic":
        kwargs["period"] = 50
    plan = small_plan(**kwargs)
    service, died = asyncio.run(fleet_with_a_takeover(plan, victim, kind, nth, monkeypatch))
    want = actorrl.simulate(actorrl.envs.riverswim(6), seed=1, engine="actors", **kwargs)
    assert_same_run(service.result, want)
    assert service.replacements[victim] == service.live.replacements[victim] == int(died)
    assert died or (kind is msg.SyncRequest and want.triggers[victim] < nth)


def test_a_takeover_with_lognormal_speeds_and_latency_is_exact(monkeypatch):
    kwargs = {"agents": 4, "horizon": 800, "latency": 1.5,
              "speeds": actorrl.durations.lognormal(0.5)}
    plan = small_plan(**kwargs)
    service, died = asyncio.run(fleet_with_a_takeover(plan, 2, msg.Counts, 4, monkeypatch))
    assert died
    want = actorrl.simulate(actorrl.envs.riverswim(6), seed=1, engine="actors", **kwargs)
    assert_same_run(service.result, want)


@pytest.fixture
async def served():
    service = CoordinatorService(small_plan(agents=2), TOKEN, hold_seconds=0.3)
    runner, url = await serve(service)
    async with aiohttp.ClientSession() as session:
        yield service, url, session
    await runner.cleanup()


async def post_join(session, url, agent=None, key=None):
    headers = {**AUTH, **({"X-Agent-Key": key} if key else {})}
    async with session.post(f"{url}/v1/join", json={"agent": agent}, headers=headers) as r:
        return r.status, await r.json()


async def test_a_held_slot_is_refused_until_its_holder_is_silent(served):
    service, url, session = served
    status, first = await post_join(session, url, agent=1)
    assert status == 200 and first["agent"] == 1 and first["resume"] is None
    status, again = await post_join(session, url, agent=1)  # another process, holder live
    assert status == 409 and "held by a live process" in again["error"]
    status, same = await post_join(session, url, agent=1, key=first["key"])  # reconnecting
    assert status == 200 and same["key"] == first["key"]
    assert service.replacements[1] == 0
    await asyncio.sleep(0.35)  # silent for longer than the hold: a new process takes over
    status, taken = await post_join(session, url, agent=1)
    assert status == 200 and taken["key"] != first["key"] and service.replacements[1] == 1
    status, old = await post_join(session, url, agent=1, key=first["key"])
    assert status == 409 and "taken over" in old["error"]
    # a free join takes the never-joined slot, not the replaced one; then the fleet is full
    status, free = await post_join(session, url)
    assert status == 200 and free["agent"] == 0
    status, full = await post_join(session, url)
    assert status == 409 and "--agent ID" in full["error"]


async def test_agent_requests_need_the_slots_key(served):
    service, url, session = served
    _, joined = await post_join(session, url, agent=0)
    await asyncio.sleep(0.35)
    _, new = await post_join(session, url, agent=0)  # takes the slot over
    for headers, status, text in [
        (AUTH, 401, "missing agent key"),
        ({**AUTH, "X-Agent-Key": "forged"}, 403, "wrong agent key"),
        ({**AUTH, "X-Agent-Key": joined["key"]}, 409, "taken over"),
        ({**AUTH, "X-Agent-Key": new["key"]}, 200, ""),
    ]:
        async with session.get(f"{url}/v1/events?agent=0&timeout=0", headers=headers) as r:
            assert r.status == status, await r.text()
            assert text in (await r.json()).get("error", "")
        body = {"agent": 0, "reply_to": 1,
                "message": {"type": "SyncRequest", "epoch": 0, "agent": 0, "time": 0.5}}
        async with session.post(f"{url}/v1/sync", json=body, headers=headers) as r:
            # with the right key the request gets past identity to the run's own checks
            assert r.status == (status if status != 200 else 409), await r.text()
            assert text in (await r.json())["error"]
    assert service.coordinator.total == 0


async def test_a_killed_process_cannot_speak_after_its_takeover(monkeypatch):
    """The old process, if it comes back, is refused and ends with a clear error."""
    plan = small_plan(agents=1)
    service = CoordinatorService(plan, TOKEN, hold_seconds=0.05)
    runner, url = await serve(service)
    try:
        async with aiohttp.ClientSession() as session:
            transport = HttpAgentTransport(session, url, TOKEN, 0)
            joined = await transport.request("POST", "/v1/join", json={"agent": 0})
            transport.identify(0, joined["key"])
            await asyncio.sleep(0.1)
            async with aiohttp.ClientSession() as other, other.post(
                    f"{url}/v1/join", json={"agent": 0}, headers=AUTH) as r:
                assert r.status == 200
            with pytest.raises(ApiError, match="taken over"):
                await transport.to_coordinator(msg.SyncRequest(0, 0, 0.5))
    finally:
        await runner.cleanup()


async def test_membership_survives_a_restart_before_the_first_sync(tmp_path):
    """Who has joined is persisted from the first join: after a restart the members keep
    their slots (and keys) and a new agent takes a free slot."""
    state = tmp_path / "state.sqlite"
    plan = small_plan(agents=3)
    first = CoordinatorService(plan, TOKEN, state)
    runner, url = await serve(first)
    async with aiohttp.ClientSession() as session:
        _, a = await post_join(session, url)
        _, b = await post_join(session, url)
    await runner.cleanup()  # the coordinator is gone before the run started
    second = CoordinatorService(plan, TOKEN, state, hold_seconds=0.05)
    assert second.keys == {0: a["key"], 1: b["key"]}
    runner, url = await serve(second)
    async with aiohttp.ClientSession() as session:
        _, c = await post_join(session, url)
        assert c["agent"] == 2
        status, _ = await post_join(session, url, agent=0, key=a["key"])
        assert status == 200
    await runner.cleanup()
