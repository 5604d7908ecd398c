"""The HTTP API: authentication, validation without state change, idempotency, OpenAPI."""

from __future__ import annotations

import asyncio
import json

import jsonschema
import msgspec
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from service_support import AUTH, TOKEN, as_agent, small_plan

from actorrl.runtime import messages as msg
from actorrl.service import live
from actorrl.service.api import openapi


async def join(client, agent=None):
    response = await client.post("/v1/join", json={"agent": agent}, headers=AUTH)
    assert response.status == 200, await response.text()
    return await response.json()


def state(service):
    c = service.coordinator
    return (c.total, c.transitions.tobytes(), c.reward_sums.tobytes(), len(service.replies),
            len(service.transport.inbox), c.epoch, tuple(sorted(service.joined)))


async def test_requests_need_the_bearer_token(service_client):
    _service, client = service_client
    response = await client.get("/v1/status")
    assert response.status == 401
    assert "missing bearer token" in (await response.json())["error"]
    response = await client.get("/v1/status", headers={"Authorization": "Bearer nope"})
    assert response.status == 403 and (await response.json()) == {"error": "wrong bearer token",
                                                                  "status": 403}
    assert (await client.get("/v1/status", headers=AUTH)).status == 200
    assert (await client.get("/v1/openapi.json")).status == 200  # the document is public


async def test_join_assigns_slots_and_refuses_a_full_fleet(service_client):
    service, client = service_client
    first = await join(client)
    assert first["agent"] == 0 and first["plan"]["agents"] == 2
    assert len(first["plan"]["transitions"]) == 6
    assert service.task is None  # the run starts when the fleet is complete
    assert (await join(client))["agent"] == 1
    assert service.task is not None
    response = await client.post("/v1/join", json={}, headers=AUTH)
    assert response.status == 409 and "full" in (await response.json())["error"]
    rejoin = await client.post("/v1/join", json={"agent": 1}, headers=as_agent(service, 1))
    assert (await rejoin.json())["agent"] == 1  # reconnecting with the agent's key is fine
    response = await client.post("/v1/join", json={"agent": 7}, headers=AUTH)
    assert response.status == 422


def counts_body(agent=0, epoch=0, reply_to=1, rows=((0, 1, 1, 2),), pairs=((0, 1),),
                sums=(1.0,), steps=2):
    return {"agent": agent, "reply_to": reply_to,
            "message": {"type": "Counts", "epoch": epoch, "agent": agent, "steps": steps,
                        "transitions": [list(r) for r in rows], "pairs": [list(p) for p in pairs],
                        "reward_sums": list(sums)}}


@pytest.mark.parametrize(
    ("body", "status", "text"),
    [
        (b"{not json", 400, "malformed JSON"),
        (json.dumps({"agent": 0}).encode(), 422, "invalid request"),
        (json.dumps(counts_body(rows=((0, 9, 1, 2),))).encode(), 422, "outside S = 6, A = 2"),
        (json.dumps(counts_body(rows=((0, 1, 1, -2),), steps=-2)).encode(), 422,
         "Expected `int` >= 0"),
        (json.dumps(counts_body(rows=((0, 1, 1, 0),), steps=0)).encode(), 422,
         "Expected `int` >= 1"),
        (json.dumps(counts_body(steps=3)).encode(), 409, "steps = 3 but the transitions count 2"),
        (json.dumps(counts_body(sums=(5.0,))).encode(), 409, "not in [0, 2]"),
        (json.dumps(counts_body(pairs=((3, 0),))).encode(), 409, "has no transition"),
        (json.dumps(counts_body(sums=())).encode(), 409, "1 pairs but 0 reward sums"),
        (json.dumps(counts_body(reply_to=7)).encode(), 409, "asks for no answer"),
        (json.dumps({**counts_body(), "extra": 1}).encode(), 422, "unknown field"),
        (json.dumps(counts_body(epoch=5)).encode(), 409, "current epoch is 0"),
        (json.dumps(counts_body(agent=1)).encode(), 409, "has not joined"),
        (json.dumps({**counts_body(), "message": {"type": "Pause", "epoch": 0, "until": 1.0}}
                    ).encode(), 422, "takes a Counts message"),
    ],
)
async def test_invalid_uploads_are_rejected_and_change_nothing(service_client, body, status,
                                                               text):
    service, client = service_client
    await join(client)
    before = state(service)
    response = await client.post("/v1/counts", data=body,
                                 headers={**as_agent(service),
                                          "Content-Type": "application/json"})
    assert response.status == status
    payload = await response.json()
    assert text in payload["error"] and payload["status"] == status
    assert state(service) == before


async def test_oversized_bodies_get_413(service_client):
    service, client = service_client
    await join(client)
    before = state(service)
    response = await client.post("/v1/counts", data=b"x" * (2 << 20),
                                 headers=as_agent(service))
    assert response.status == 413 and (await response.json())["status"] == 413
    assert state(service) == before


async def periodic_upload(client):
    """A periodic run with both agents joined: agent 0's real upload of epoch 0 (as its
    own core computes it) in an envelope answering the event that asks for it."""
    from aiohttp.test_utils import TestClient, TestServer

    from actorrl.runtime.agent import AgentCore
    from actorrl.service.server import CoordinatorService

    plan = small_plan(algorithm="periodic", period=40)
    service = CoordinatorService(plan, TOKEN)
    client = TestClient(TestServer(service.app()))
    await client.start_server()
    await join(client)
    await join(client)
    for _ in range(100):
        events = await (await client.get("/v1/events?agent=0&timeout=1",
                                         headers=as_agent(service))).json()
        asks = [e for e in events["events"] if e["message"]["type"] == "Advance"]
        if asks:
            break
    seq, until = asks[0]["seq"], asks[0]["message"]["until"]
    core = AgentCore(0, plan.environment(), plan.seed, plan.duration_kind, plan.speeds[0],
                     plan.sigma, *plan.trigger(0), plan.checkpoint_ticks(), grid=plan.grid)
    core.begin_epoch(0, service.coordinator.log.policies[0], np.zeros((6, 2), dtype=int))
    core.advance(until)
    counts = core.cut_and_take(until)[1]
    return service, client, {"agent": 0, "reply_to": seq,
                             "message": json.loads(msg.encode(counts)),
                             "state": msgspec.to_builtins(core.checkpoint())}


async def test_uploads_are_idempotent():
    service, client, upload = await periodic_upload(None)
    try:
        first = await client.post("/v1/counts", json=upload, headers=as_agent(service))
        assert await first.json() == {"ok": True, "duplicate": False}
        again = await client.post("/v1/counts", json=upload, headers=as_agent(service))
        assert await again.json() == {"ok": True, "duplicate": True}
        wrong = dict(upload, message={**upload["message"], "steps": 1,
                                      "transitions": [[0, 0, 0, 1]], "pairs": [[0, 0]],
                                      "reward_sums": [0.0]})
        response = await client.post("/v1/counts", json=wrong, headers=as_agent(service))
        assert response.status == 409 and "completed" in (await response.json())["error"]
    finally:
        await client.close()


async def test_bad_queries_are_rejected(service_client):
    service, client = service_client
    await join(client)
    for query in ("", "?agent=x", "?agent=5", "?agent=0&after=-1", "?agent=0&timeout=99"):
        response = await client.get("/v1/events" + query, headers=as_agent(service))
        assert response.status == 422, query
    response = await client.get("/v1/events?agent=0&after=1", headers=as_agent(service))
    assert response.status == 409  # no event yet
    response = await client.get("/v1/events?agent=1", headers=as_agent(service))
    assert response.status == 409


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.recursive(st.none() | st.booleans() | st.integers(-3, 10**12) | st.floats()
                    | st.text(max_size=8),
                    lambda inner: st.lists(inner, max_size=4)
                    | st.dictionaries(st.sampled_from(["agent", "reply_to", "message", "type",
                                                       "epoch", "steps", "transitions"]), inner,
                                      max_size=5),
                    max_leaves=12),
       st.sampled_from(["counts", "sync", "progress", "report", "join"]))
async def test_fuzzed_bodies_never_5xx_and_never_change_state(service_client, body, endpoint):
    service, client = service_client
    if not service.joined:
        await join(client)
    before = state(service)
    response = await client.post(f"/v1/{endpoint}", data=json.dumps(body),
                                 headers={**as_agent(service),
                                          "Content-Type": "application/json"})
    assert response.status < 500
    if response.status != 200:
        assert state(service) == before


async def test_every_route_is_documented_and_responses_match_the_schemas(service_client):
    service, client = service_client
    document = openapi()
    routes = {r.resource.canonical for r in service.app().router.routes()}
    assert routes - live.ROUTES == set(document["paths"])  # the live page is for people
    schemas = document["components"]["schemas"]

    def check(payload, name):
        schema = {**schemas[name], "components": {"schemas": schemas}}
        jsonschema.validate(payload, json.loads(json.dumps(schema)),
                            cls=jsonschema.Draft202012Validator)

    joined = await join(client)
    check(joined, "JoinResponse")
    await join(client)
    for path, name in [("/v1/status", "Status"), ("/v1/metrics", "Metrics")]:
        response = await client.get(path, headers=AUTH)
        check(await response.json(), name)
    events = await (await client.get("/v1/events?agent=0&timeout=2",
                                     headers=as_agent(service))).json()
    check(events, "EventList")
    for event in events["events"]:
        check(event, "Event")
    response = await client.get("/v1/policy", headers=AUTH)
    check(await response.json(), "PolicyView")
    upload = await client.post("/v1/counts", json=counts_body(epoch=0, reply_to=99),
                               headers=as_agent(service))
    check(await upload.json(), "Error")
    check(await (await client.get("/v1/status")).json(), "Error")


def test_the_plan_survives_json():
    import msgspec

    from actorrl.runtime.plan import RunPlan

    plan = small_plan()
    assert msgspec.json.decode(msgspec.json.encode(plan), type=RunPlan) == plan
    assert TOKEN not in msgspec.json.encode(plan).decode()
    assert msg.decode(msg.encode(msg.Policy(0, 0.0, [0], [[0, 0]], 3))).agents == 3


async def test_shutdown_closes_the_websockets():
    from aiohttp import WSMsgType
    from aiohttp.test_utils import TestClient, TestServer

    from actorrl.service.server import CoordinatorService

    service = CoordinatorService(small_plan(), TOKEN)
    client = TestClient(TestServer(service.app()))
    await client.start_server()
    await join(client)
    ws = await client.ws_connect("/v1/ws?agent=0", headers=as_agent(service))
    await service.close()  # what `serve` does before the runner's cleanup
    frame = await ws.receive()
    assert frame.type in (WSMsgType.CLOSE, WSMsgType.CLOSED)
    assert ws.close_code == 1001
    await client.close()


async def test_a_rejected_request_does_not_touch_last_seen(service_client):
    service, client = service_client
    await join(client)
    seen = dict(service.last_seen)
    response = await client.post("/v1/counts", json=counts_body(steps=9), headers=as_agent(service))
    assert response.status == 409
    assert service.last_seen == seen


async def test_metrics_count_the_agents_posts_as_the_result_does(service_client):
    """/v1/metrics counts the agents' uploads and control posts too: at the end of a run it
    shows exactly the result's messages, bytes and control messages."""
    from actorrl.service.remote import run_agent

    service, client = service_client
    url = str(client.make_url("")).rstrip("/")
    await asyncio.gather(*(run_agent(url, TOKEN, session=client.session) for _ in range(2)))
    await service.done.wait()
    metrics = await (await client.get("/v1/metrics", headers=AUTH)).json()
    result = service.result
    assert metrics["messages"] == result.messages and metrics["bytes"] == result.bytes
    assert metrics["control_messages"] == result.control_messages
    assert metrics["control_messages"]["progress"] > 0 and metrics["messages"]["counts"] > 0


async def raw_status(client, headers: bytes, path: str = "/v1/status") -> int:
    """The status of a GET sent as raw bytes (headers no HTTP library would write)."""
    reader, writer = await asyncio.open_connection(client.host, client.port)
    writer.write(b"GET " + path.encode() + b" HTTP/1.1\r\nHost: x\r\n" + headers +
                 b"Connection: close\r\n\r\n")
    await writer.drain()
    status_line = await reader.readline()
    writer.close()
    return int(status_line.split()[1])


@pytest.mark.parametrize("secret", [b"\xff\xfe", "é".encode(), "jeton-é".encode("latin-1"),
                                    "秘密".encode()])
async def test_undecodable_or_non_ascii_secrets_are_refused_not_a_crash(service_client,
                                                                        secret):
    service, client = service_client
    before = state(service)
    assert await raw_status(client, b"Authorization: Bearer " + secret + b"\r\n") == 403
    token = AUTH["Authorization"].encode()
    assert await raw_status(client, b"Authorization: " + token + b"\r\nX-Agent-Key: " +
                            secret + b"\r\n") == 200  # a key is only checked on join
    assert state(service) == before


def test_same_secret_compares_any_text():
    from actorrl.service.membership import same_secret

    assert same_secret("abc", "abc") and not same_secret("abc", "abd")
    assert not same_secret("\udcff\udcfe", "abc") and not same_secret("秘密", "abc")
    assert same_secret("秘密", "秘密")
