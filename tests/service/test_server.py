"""The coordinator service refuses every bad request before it touches state: against a
real aiohttp server on loopback and real clients, during real runs."""

from __future__ import annotations

import asyncio
import logging

import numpy as np
import pytest
from aiohttp import WSServerHandshakeError
from aiohttp.test_utils import TestClient, TestServer
from service_support import AUTH, TOKEN, as_agent, small_plan

from actorrl.runtime.simulation import simulate_actors
from actorrl.service import api
from actorrl.service.remote import run_agent
from actorrl.service.server import CoordinatorService


async def serve(plan):
    service = CoordinatorService(plan, TOKEN)
    client = TestClient(TestServer(service.app()))
    await client.start_server()
    return service, client


async def join_all(service, client):
    for _ in range(service.plan.agents):
        response = await client.post("/v1/join", json={}, headers=AUTH)
        assert response.status == 200


async def first_event(service, client, agent, kind):
    """The number of the first event of ``kind`` in the agent's log."""
    for _ in range(50):
        events = await (await client.get(f"/v1/events?agent={agent}&timeout=1",
                                          headers=as_agent(service, agent))).json()
        for event in events["events"]:
            if event["message"]["type"] == kind:
                return event["seq"]
        await asyncio.sleep(0.02)
    raise AssertionError(f"no {kind} event for agent {agent}")


def snapshot(service):
    c = service.coordinator
    return (c.total, c.transitions.tobytes(), c.reward_sums.tobytes(), len(service.replies),
            len(service.transport.inbox), c.epoch)


def same_result(a, b):
    assert a.sync_times.tolist() == b.sync_times.tolist()
    assert a.policies.tolist() == b.policies.tolist()
    assert a.steps.tolist() == b.steps.tolist()
    np.testing.assert_array_equal(a.regret, b.regret)


def envelope(kind, reply_to=1, agent=0, **fields):
    return {"agent": agent, "reply_to": reply_to,
            "message": {"type": kind, "agent": agent, **fields}}


@pytest.mark.parametrize("pair", [[10**8, 0], [6, 0], [-1, 0], [0, 2]])
async def test_mod_ucrl2_progress_with_a_pair_outside_the_mdp_is_refused(pair):
    service, client = await serve(small_plan(algorithm="mod-ucrl2"))
    try:
        await join_all(service, client)
        seq = await first_event(service, client, 0, "Advance")
        before = snapshot(service)
        body = envelope("Progress", seq, epoch=0, time=1.0, times=[1.0], pairs=[pair])
        response = await client.post("/v1/progress", json=body, headers=as_agent(service))
        assert response.status == 422, await response.text()
        assert snapshot(service) == before
    finally:
        await client.close()


async def test_mod_ucrl2_progress_must_list_the_agents_real_steps():
    service, client = await serve(small_plan(algorithm="mod-ucrl2"))
    try:
        await join_all(service, client)
        seq = await first_event(service, client, 0, "Advance")
        until = service.grants.event(0, seq).until
        steps = service.step_bounds[0]
        n = steps.steps_by(until)
        times = steps.times(1, n).tolist()
        policy = service.coordinator.log.policies[0]
        pairs = [[0, int(policy[0])]] * n
        before = snapshot(service)
        for bad in (dict(times=times[:-1], pairs=pairs),  # lengths differ
                    dict(times=times[::-1], pairs=pairs),  # not monotone
                    dict(times=[t + 0.5 for t in times], pairs=pairs),  # not its times
                    dict(times=[*times, until + 1], pairs=[*pairs, pairs[0]]),  # too many
                    dict(times=times, pairs=[[0, 1 - int(policy[0])]] * n)):  # not the policy
            body = envelope("Progress", seq, epoch=0, time=times[-1], **bad)
            response = await client.post("/v1/progress", json=body, headers=as_agent(service))
            assert response.status in (409, 422), bad
        assert snapshot(service) == before
    finally:
        await client.close()


@pytest.mark.parametrize("count", [2**64 - 1, 2**63 - 1, 2**62])
async def test_huge_counts_are_refused_with_422(count):
    service, client = await serve(small_plan())
    try:
        await join_all(service, client)
        before = snapshot(service)
        body = envelope("Counts", 1, epoch=0, steps=count, transitions=[[0, 1, 1, count]],
                        pairs=[[0, 1]], reward_sums=[0.0])
        response = await client.post("/v1/counts", json=body, headers=as_agent(service))
        assert response.status == 422, await response.text()
        assert snapshot(service) == before
    finally:
        await client.close()


async def test_counts_beyond_the_agents_steps_and_repeated_pairs_are_refused():
    service, client = await serve(small_plan())
    try:
        await join_all(service, client)
        seq = await first_event(service, client, 0, "Advance")
        before = snapshot(service)
        for rows, pairs, sums in (
                ([[0, 1, 1, 2**40]], [[0, 1]], [0.0]),  # more than 400 steps can give
                ([[0, 1, 1, 1], [0, 1, 1, 1]], [[0, 1]], [0.0]),  # a row twice
                ([[0, 1, 1, 2]], [[0, 1], [0, 1]], [1.0, 1.0])):  # a pair twice
            body = envelope("Counts", seq, epoch=0, steps=sum(r[3] for r in rows),
                            transitions=rows, pairs=pairs, reward_sums=sums)
            response = await client.post("/v1/counts", json=body, headers=as_agent(service))
            assert response.status == 409, await response.text()
        assert snapshot(service) == before
    finally:
        await client.close()


async def inject_while_running(service, client, bodies):
    """POST each (path, body) again and again while the run goes on; every answer must be
    a refusal (4xx, never 2xx or 5xx)."""
    statuses = []
    while not service.done.is_set():
        if 0 not in service.keys:  # sent as agent 0's own process, with its key
            await asyncio.sleep(0.005)
            continue
        for path, make in bodies:
            epoch = service.coordinator.epoch
            reply_to = service.transport.last_seq(0)
            response = await client.post(path, json=make(epoch, reply_to),
                                         headers=as_agent(service))
            statuses.append(response.status)
        await asyncio.sleep(0.005)
    return statuses


async def test_overflowing_counts_injected_into_a_real_run_change_nothing():
    plan = small_plan(horizon=300.0)
    expected = await asyncio.to_thread(simulate_actors, plan, transport="queue")
    service, client = await serve(plan)
    try:
        url = str(client.make_url("")).rstrip("/")

        def counts(count):
            return ("/v1/counts", lambda epoch, seq: envelope(
                "Counts", seq, epoch=epoch, steps=count, transitions=[[0, 1, 1, count]],
                pairs=[[0, 1]], reward_sums=[0.0]))

        def stepwise(epoch, seq):  # 2^63 - 1, then + 2 would wrap visits negative
            return envelope("Counts", seq, epoch=epoch, steps=2**63 + 1,
                            transitions=[[0, 1, 1, 2**63 - 1], [0, 1, 2, 2]],
                            pairs=[[0, 1]], reward_sums=[0.0])

        agents = asyncio.gather(*(run_agent(url, TOKEN, session=client.session)
                                  for _ in range(plan.agents)))
        injected = inject_while_running(service, client, [
            counts(2**64 - 1), counts(2**63 - 1), counts(2**62), ("/v1/counts", stepwise)])
        _, statuses = await asyncio.gather(agents, injected)
        assert statuses and set(statuses) == {422}
        assert service.error is None
        same_result(service.result, expected)
    finally:
        await client.close()


async def test_events_after_beyond_the_log_are_refused_and_the_log_is_kept():
    service, client = await serve(small_plan())
    try:
        await join_all(service, client)
        await first_event(service, client, 1, "Advance")
        kept = list(service.transport.logs[1])
        assert kept
        response = await client.get(f"/v1/events?agent=1&after={10**12}&timeout=0",
                                    headers=as_agent(service, 1))
        assert response.status == 409
        assert "last event" in (await response.json())["error"]
        assert service.transport.logs[1] == kept
        events = await (await client.get("/v1/events?agent=1&timeout=0",
                                         headers=as_agent(service, 1))).json()
        assert [e["seq"] for e in events["events"]] == [seq for seq, _ in kept]
    finally:
        await client.close()


async def test_405_keeps_its_allow_header():
    _service, client = await serve(small_plan())
    try:
        response = await client.post("/v1/status", headers=AUTH)
        assert response.status == 405
        assert "GET" in response.headers["Allow"]
        assert (await response.json())["status"] == 405
    finally:
        await client.close()


async def test_unknown_fields_and_past_epochs_are_checked():
    service, client = await serve(small_plan())
    try:
        await join_all(service, client)
        seq = await first_event(service, client, 0, "Advance")
        body = envelope("Progress", seq, epoch=0, time=1.0)
        body["message"]["extra"] = 1
        response = await client.post("/v1/progress", json=body, headers=as_agent(service))
        assert response.status == 422 and "unknown field" in (await response.json())["error"]
        body = {**envelope("Progress", seq, epoch=0, time=1.0), "extra": 1}
        refused = await client.post("/v1/progress", json=body, headers=as_agent(service))
        assert refused.status == 422
        body = envelope("Progress", seq, epoch=-1, time=1.0)
        refused = await client.post("/v1/progress", json=body, headers=as_agent(service))
        assert refused.status == 422
        before = snapshot(service)
        # a progress at a time the agent cannot be at: refused, whatever the epoch
        body = envelope("Progress", seq, epoch=0, time=0.123)
        refused = await client.post("/v1/progress", json=body, headers=as_agent(service))
        assert refused.status == 409
        assert snapshot(service) == before
    finally:
        await client.close()


async def test_a_past_epochs_message_is_validated_not_acknowledged_unchecked():
    plan = small_plan(horizon=200.0)
    service, client = await serve(plan)
    try:
        url = str(client.make_url("")).rstrip("/")
        await asyncio.gather(*(run_agent(url, TOKEN, session=client.session)
                               for _ in range(plan.agents)))
        assert service.coordinator.epoch > 0
        pause = next(seq for seq, grant in service.grants.events[0].items()
                     if grant.kind.__name__ == "Pause" and grant.epoch == 0)
        bad = envelope("Counts", pause, epoch=0, steps=3, transitions=[[0, 1, 1, 3]],
                       pairs=[[0, 1]], reward_sums=[0.0])
        response = await client.post("/v1/counts", json=bad, headers=as_agent(service))
        assert response.status == 409, await response.text()
    finally:
        await client.close()


async def test_a_malformed_header_line_never_logs_the_token(caplog):
    _service, client = await serve(small_plan())
    try:
        caplog.set_level(logging.DEBUG)
        reader, writer = await asyncio.open_connection(client.host, client.port)
        writer.write(b"GET /v1/status HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer "
                     + TOKEN.encode() + b"\r\nthis is not a header\x01\r\n\r\n")
        await writer.drain()
        answer = await reader.read(1000)
        writer.close()
        assert answer.split(b" ")[1] == b"400"
        await asyncio.sleep(0.05)
        assert TOKEN not in caplog.text
        assert "malformed HTTP request" in caplog.text
    finally:
        await client.close()


async def test_a_request_line_over_the_limit_gets_the_documented_plain_400():
    service, client = await serve(small_plan())
    try:
        document = await (await client.get("/v1/openapi.json", headers=AUTH)).json()
        answer = document["paths"]["/v1/events"]["get"]["responses"]["400"]
        assert set(answer["content"]) == {"application/json", "text/plain"}
        before = snapshot(service)
        for extra in (api.MAX_LINE // 2, api.MAX_LINE):  # under the limit: the route answers
            response = await client.get("/v1/events?agent=0" + "&agent=1" * (extra // 8),
                                        headers=AUTH)
            assert response.status in (400, 409, 422)
            kind = response.content_type
            assert kind == ("application/json" if extra < api.MAX_LINE else "text/plain")
        assert snapshot(service) == before
    finally:
        await client.close()


async def test_metrics_expose_round_seconds():
    plan = small_plan(horizon=200.0)
    service, client = await serve(plan)
    try:
        url = str(client.make_url("")).rstrip("/")
        await asyncio.gather(*(run_agent(url, TOKEN, session=client.session)
                               for _ in range(plan.agents)))
        metrics = await (await client.get("/v1/metrics", headers=AUTH)).json()
        rounds = metrics["round_seconds"]
        assert rounds["rounds"] == service.round_seconds and len(rounds["rounds"]) > 2
        assert rounds["p50"] == pytest.approx(float(np.quantile(rounds["rounds"], 0.5)))
        assert min(rounds["rounds"]) <= rounds["p50"] <= rounds["p95"] <= max(rounds["rounds"])
    finally:
        await client.close()


async def test_long_polls_and_websockets_per_agent_are_capped():
    service, client = await serve(small_plan())
    try:
        await client.post("/v1/join", json={}, headers=AUTH)
        polls = [asyncio.ensure_future(client.get("/v1/events?agent=0&timeout=3",
                                                  headers=as_agent(service)))
                 for _ in range(service.polls_per_agent)]
        await asyncio.sleep(0.2)
        response = await client.get("/v1/events?agent=0&timeout=3", headers=as_agent(service))
        assert response.status == 429 and "long polls" in (await response.json())["error"]
        for poll in polls:
            answer = await poll
            assert answer.status == 200
            await answer.read()
        sockets = [await client.ws_connect("/v1/ws?agent=0", headers=as_agent(service))
                   for _ in range(service.sockets_per_agent)]
        with pytest.raises(WSServerHandshakeError) as refused:
            await client.ws_connect("/v1/ws?agent=0", headers=as_agent(service))
        assert refused.value.status == 429
        for ws in sockets:
            await ws.close()
        await asyncio.sleep(0.1)
        ws = await client.ws_connect("/v1/ws?agent=0", headers=as_agent(service))  # slots freed
        await ws.close()
    finally:
        await client.close()


async def test_join_attempts_are_rate_limited():
    service, client = await serve(small_plan())
    try:
        statuses = [(await client.post("/v1/join", json={"agent": 0},  # rejoins: the key
                                       headers=as_agent(service) if service.keys else AUTH)
                     ).status for _ in range(service.join_limit.burst + 5)]
        assert statuses[:service.join_limit.burst] == [200] * service.join_limit.burst
        assert 429 in statuses[service.join_limit.burst:]
        response = await client.post("/v1/join", json={"agent": 0}, headers=as_agent(service))
        if response.status == 429:
            assert response.headers["Retry-After"] == "1"
            assert "too many join attempts" in (await response.json())["error"]
    finally:
        await client.close()
