"""A gossip peer's HTTP face: posts are signed per link, and every bad post is refused
with a clear 4xx before it changes anything."""

from __future__ import annotations

import pytest
from aiohttp.test_utils import TestClient, TestServer
from peer_support import exchange, ledgers
from service_support import AUTH, TOKEN, small_plan

from actorrl.runtime import messages as msg
from actorrl.runtime.gossip import _digest
from actorrl.service.api import Invalid
from actorrl.service.peer import (
    SENDER_HEADER,
    SIGNATURE_HEADER,
    encode,
    link_key,
    peer_app,
    sign,
)
from actorrl.service.peer_protocol import Reached


def paused(fleet) -> bool:
    """Peer 0 has fixed epoch 1's pause (at tau), peer 1 has not sent its counts yet."""
    zero = fleet[0]
    return zero.epoch == 1 and zero.tau is not None and 1 not in zero.accepted


@pytest.fixture
async def paused_peer():
    """``(ledger, client, fleet)``: peer 0 of a 3-peer run on a real aiohttp test server,
    paused in epoch 1 and waiting for peer 1's counts."""
    plan = small_plan(agents=3)
    fleet = ledgers(plan)
    exchange(fleet, lambda f: f[0].epoch == 1 and f[0].tau is not None)
    # hold back peer 1's counts: peer 0 has them only if they were delivered
    assert paused(fleet) or fleet[0].accepted.keys() >= {1}
    client = TestClient(TestServer(peer_app(fleet[0], {1: "", 2: ""}, TOKEN)))
    await client.start_server()
    yield fleet[0], client, fleet
    await client.close()


async def post(client, message, sender=1, receiver=0, token=TOKEN, signature=None):
    body = encode(message) if isinstance(message, msg.Message) else message
    headers = {SENDER_HEADER: str(sender),
               SIGNATURE_HEADER: signature or sign(link_key(token, sender, receiver), body)}
    response = await client.post("/v1/gossip", data=body, headers=headers)
    return response.status, await response.json()


def state(ledger) -> tuple:
    peer = ledger.peer
    return (ledger.epoch, ledger.tau, tuple(ledger.round.bound), tuple(ledger.round.trigger),
            sorted(ledger.accepted), tuple(ledger.steps), tuple(ledger.state),
            _digest(peer), sorted(peer.deltas), len(peer.outbox))


async def test_a_signed_post_of_the_true_counts_is_accepted_once(paused_peer):
    ledger, client, fleet = paused_peer
    true_counts = fleet[1].peer.deltas[1]
    wire = msg.msgspec.json.decode(encode(true_counts), type=msg.Counts)
    if 1 in ledger.accepted:
        assert await post(client, wire) == (200, {"ok": True, "duplicate": True})
        return
    assert await post(client, wire) == (200, {"ok": True, "duplicate": False})
    assert 1 in ledger.accepted
    assert await post(client, wire) == (200, {"ok": True, "duplicate": True})


async def test_status_needs_the_bearer_token(paused_peer):
    ledger, client, _ = paused_peer
    assert (await client.get("/v1/status")).status == 401
    assert (await client.get("/v1/status", headers={"Authorization": "Bearer x"})).status == 403
    reply = await client.get("/v1/status", headers=AUTH)
    assert reply.status == 200 and (await reply.json())["epoch"] == ledger.epoch == 1


def counts(**change):
    fields = {"epoch": 1, "agent": 1, "steps": 2, "transitions": [(0, 1, 1, 2)],
              "pairs": [(0, 1)], "reward_sums": [0.0]}
    fields.update(change)
    return msg.Counts(**fields)


HUGE = 2**64 - 1
BAD = [
    # (message or raw body, status, words in the error)
    (b"{not json", 400, "malformed JSON"),
    (b'{"type": "Done", "agent": 2}', 422, "invalid gossip message"),
    (b'{"type": "Aggregate", "epoch": 1}', 422, "invalid gossip message"),
    (counts(steps=HUGE, transitions=[(0, 1, 1, HUGE)]), 422, "steps"),
    (counts(transitions=[(0, 5, 1, 2)]), 422, "outside"),
    (counts(steps=9), 409, "transitions count"),
    (counts(reward_sums=[3.0]), 409, "reward_sums"),
    (counts(transitions=[(0, 1, 1, 1), (0, 1, 1, 1)]), 409, "once"),
    (counts(agent=4), 422, "agent 4"),
    (counts(agent=-1), 422, "$.agent"),
    (counts(epoch=-1), 422, "epoch"),
    (counts(epoch=2), 425, "epoch 2 traffic before peer 0 has finished epoch 1"),
    (counts(epoch=10**9), 409, "epoch 1000000000"),
    (msg.SyncRequest(10**9, 1, 5.0), 409, "epoch 1000000000"),
    (msg.SyncRequest(1, 1, 400.0), 422, "no kept trigger"),
    (Reached(1, 1, 1e9), 422, "outside"),
    (Reached(1, 1, -1.0), 422, "outside"),
    (Reached(1, 1, 399.5), 422, "not on this run's grid"),
    (Reached(1, 1, 399.0, 398.0), 422, "trigger must equal"),
    (Reached(1, 1, 400.0, 400.0), 422, "trigger must equal"),
    (Reached(3, 1, 399.0), 409, "epoch 3 traffic"),
]


@pytest.mark.parametrize(("message", "status", "words"), BAD)
async def test_bad_posts_are_refused_and_change_nothing(paused_peer, message, status, words):
    ledger, client, _ = paused_peer
    before = state(ledger)
    code, payload = await post(client, message)
    assert (code, payload["status"]) == (status, status) and words in payload["error"], payload
    assert state(ledger) == before


async def test_counts_that_no_run_could_produce_are_refused(paused_peer):
    """Counts of peer 2 rebuilt from its true delta with one thing wrong each."""
    ledger, client, fleet = paused_peer
    true = msg.msgspec.json.decode(encode(fleet[2].peer.deltas[2]), type=msg.Counts)
    if 2 in ledger.accepted:
        pytest.skip("peer 2's counts already arrived")  # pragma: no cover
    s, a, s2, n = true.transitions[0]
    other_action = 1 - a
    wrong = [
        (true.__replace__(steps=true.steps + 1,
                          transitions=[(s, a, s2, n + 1), *true.transitions[1:]]),
         "steps in epoch"),
        (true.__replace__(transitions=[(s, other_action, s2, n), *true.transitions[1:]],
                          pairs=[(s, other_action), *true.pairs[1:]]), "policy action"),
        (true.__replace__(reward_sums=[0.5, *true.reward_sums[1:]]), "no sum of"),
    ]
    for message, words in wrong:
        before = state(ledger)
        code, payload = await post(client, message, sender=2)
        assert code == 422 and words in payload["error"], payload
        assert state(ledger) == before
    assert await post(client, true, sender=2) == (200, {"ok": True, "duplicate": False})


@pytest.mark.parametrize(("sender", "token", "signature", "status", "words"), [
    (7, TOKEN, None, 403, "not a neighbour"),
    (1, "another-token", None, 403, "wrong signature"),
    (1, TOKEN, "00" * 32, 403, "wrong signature"),
])
async def test_posts_are_bound_to_their_link(paused_peer, sender, token, signature, status,
                                             words):
    ledger, client, _ = paused_peer
    before = state(ledger)
    code, payload = await post(client, Reached(1, 1, 399.0), sender=sender, token=token,
                               signature=signature)
    assert code == status and words in payload["error"], payload
    assert state(ledger) == before


async def test_a_post_signed_for_another_link_is_refused(paused_peer):
    """Peer 2's signature on its link to peer 0, replayed as peer 1's post."""
    _, client, _ = paused_peer
    body = encode(Reached(1, 2, 399.0))
    headers = {SENDER_HEADER: "1", SIGNATURE_HEADER: sign(link_key(TOKEN, 2, 0), body)}
    response = await client.post("/v1/gossip", data=body, headers=headers)
    assert response.status == 403 and "wrong signature" in (await response.json())["error"]
    missing = await client.post("/v1/gossip", data=body)
    assert missing.status == 401


async def test_counts_before_the_pause_is_fixed_are_too_early():
    plan = small_plan(agents=3)
    zero = ledgers(plan)[0]
    client = TestClient(TestServer(peer_app(zero, {1: "", 2: ""}, TOKEN)))
    await client.start_server()
    try:
        code, payload = await post(client, counts(epoch=0))
        assert code == 425 and "send this again" in payload["error"]
        code, payload = await post(client, Reached(1, 1, 399.0))
        assert code == 425 and "before peer 0 has finished epoch 0" in payload["error"]
        code, payload = await post(client, Reached(2, 1, 399.0))
        assert code == 409 and "cannot exist" in payload["error"]
    finally:
        await client.close()


async def test_past_epochs_are_duplicates_without_effect(paused_peer):
    ledger, client, _ = paused_peer
    before = state(ledger)
    assert await post(client, Reached(0, 1, 400.0)) == (200, {"ok": True, "duplicate": True})
    assert await post(client, counts(epoch=0)) == (200, {"ok": True, "duplicate": True})
    assert state(ledger) == before


def test_contradicting_reports_are_refused():
    plan = small_plan(agents=3)
    zero = ledgers(plan)[0]
    assert zero.accept(1, Reached(0, 1, 50.0)) is True
    assert zero.accept(2, Reached(0, 1, 40.0)) is False  # an older bound
    with pytest.raises(Invalid, match="contradicts"):
        zero.accept(1, Reached(0, 1, 30.0, 30.0))
    assert zero.accept(1, Reached(0, 1, 60.0, 60.0)) is True
    with pytest.raises(Invalid, match="already reported"):
        zero.accept(1, Reached(0, 1, 70.0, 70.0))
    with pytest.raises(Invalid, match="contradicts"):
        zero.accept(1, Reached(0, 1, 80.0))


def test_reports_about_a_peer_are_checked_against_its_own_steps():
    """Peer 0's first step (at 1.0) triggers: that is true of it, a bound at the horizon
    or a trigger at 2.0 is not, and no step completes at 0.5 (off the run's time grid)."""
    zero = ledgers(small_plan(agents=3))[0]
    with pytest.raises(Invalid, match="did not send"):
        zero.accept(1, Reached(0, 0, 400.0))
    with pytest.raises(Invalid, match="did not send"):
        zero.accept(1, Reached(0, 0, 2.0, 2.0))
    with pytest.raises(Invalid, match="not on this run's grid") as refused:
        zero.accept(1, Reached(0, 0, 0.5, 0.5))
    assert refused.value.status == 422
    assert zero.accept(1, Reached(0, 0, 1.0, 1.0)) is False  # true: no effect
    assert zero.round.trigger[0] is None and zero.peer.outbox == []
