"""A gossip peer's HTTP face: authentication, and bad posts refused before any state change."""

from __future__ import annotations

import asyncio

import pytest
from aiohttp.test_utils import TestClient, TestServer
from service_support import AUTH, TOKEN, small_plan

from actorrl.runtime import messages as msg
from actorrl.service.peer import Done, GossipPost, check_gossip, make_peer, peer_app, run_peer

NEIGHBOURS = {1: "http://127.0.0.1:1", 2: "http://127.0.0.1:2"}


@pytest.fixture
async def peer_client():
    """``(inbox, client)`` of peer 0 of a 3-peer run, neighbours 1 and 2."""
    plan = small_plan(agents=3)
    inbox: asyncio.Queue = asyncio.Queue()
    peer = make_peer(plan, 0, NEIGHBOURS)
    client = TestClient(TestServer(peer_app(peer, plan, NEIGHBOURS, TOKEN, inbox)))
    await client.start_server()
    yield inbox, client
    await client.close()


def body(sender: int, message: msg.Message) -> bytes:
    return msg.msgspec.json.encode(GossipPost(sender, message), enc_hook=msg.encode_hook)


GOOD_COUNTS = msg.Counts(0, 1, 3, [(0, 1, 1, 2), (1, 0, 0, 1)], [(0, 1), (1, 0)], [0.0, 1.0])


async def test_a_neighbours_messages_are_queued(peer_client):
    inbox, client = peer_client
    for message in (GOOD_COUNTS, msg.SyncRequest(0, 1, 5.0), Done(2)):
        response = await client.post("/v1/gossip", data=body(1, message), headers=AUTH)
        assert response.status == 200, await response.text()
    received = [inbox.get_nowait() for _ in range(inbox.qsize())]
    assert [sender for sender, _ in received] == [1, 1, 1]
    assert received[0][1].transitions == [(0, 1, 1, 2), (1, 0, 0, 1)]
    assert received[2][1] == Done(2)


async def test_status_and_gossip_need_the_bearer_token(peer_client):
    inbox, client = peer_client
    assert (await client.get("/v1/status")).status == 401
    response = await client.get("/v1/status", headers={"Authorization": "Bearer nope"})
    assert response.status == 403
    assert (await client.post("/v1/gossip", data=body(1, Done(1)))).status == 401
    status = await client.get("/v1/status", headers=AUTH)
    assert status.status == 200 and (await status.json())["peer"] == 0
    assert inbox.empty()


@pytest.mark.parametrize(("data", "status", "words"), [
    (b"{not json", 400, "malformed JSON"),
    (b'{"sender": 1}', 422, "invalid gossip message"),
    (body(7, Done(2)), 409, "not a neighbour"),
    (body(1, msg.Counts(0, 1, 2, [(0, 5, 1, 2)], [(0, 5)], [0.0])), 422, "outside"),
    (body(1, msg.Counts(0, 1, 9, [(0, 1, 1, 2)], [(0, 1)], [0.0])), 409, "transitions count"),
    (body(1, msg.Counts(0, 1, 2, [(0, 1, 1, 2)], [(0, 1)], [3.0])), 409, "reward_sums"),
    (body(1, msg.Counts(0, 4, 2, [(0, 1, 1, 2)], [(0, 1)], [0.0])), 422, "agent 4"),
    (body(1, msg.Counts(-1, 1, 2, [(0, 1, 1, 2)], [(0, 1)], [0.0])), 422, "epoch"),
    (body(1, msg.SyncRequest(0, 1, 1e9)), 422, "outside [0, horizon"),
    (body(1, Done(-1)), 422, "agent -1"),
])
async def test_bad_posts_are_refused_and_nothing_is_queued(peer_client, data, status, words):
    inbox, client = peer_client
    response = await client.post("/v1/gossip", data=data, headers=AUTH)
    assert response.status == status
    payload = await response.json()
    assert payload["status"] == status and words in payload["error"], payload
    assert inbox.empty()


def test_spanning_tree_aggregates_are_refused_over_http():
    from actorrl.runtime.gossip import Aggregate
    from actorrl.service.api import Invalid

    with pytest.raises(Invalid, match="aggregates are not accepted"):
        check_gossip(Aggregate(0, 1, False, 0, [], [], []), small_plan(agents=3))


async def test_a_refusing_neighbour_ends_the_peer_with_a_clear_error(unused_tcp_port_factory):
    """A neighbour that does not list this peer back refuses its messages: the peer stops
    with an error naming the neighbour instead of waiting forever."""
    plan = small_plan(agents=2, horizon=50.0)
    ports = [unused_tcp_port_factory(), unused_tcp_port_factory()]
    zero = asyncio.create_task(run_peer(plan, 0, ("127.0.0.1", ports[0]),
                                        {1: f"http://127.0.0.1:{ports[1]}"}, TOKEN, 1e-3))
    # peer 1 lists nobody (a wrong --peers): it refuses peer 0's posts with 409
    one = asyncio.create_task(run_peer(plan, 1, ("127.0.0.1", ports[1]),
                                       {}, TOKEN, 1e-3))
    with pytest.raises(Exception, match="refused a message") as caught:
        await asyncio.wait_for(zero, 30)
    assert "not a neighbour" in str(caught.value)
    one.cancel()
    with pytest.raises(asyncio.CancelledError):
        await one
