"""Mailboxes, the queue transport's accounting, and the clocks (no wall-clock sleeping)."""

from __future__ import annotations

import asyncio

import numpy as np
import pytest

import actorrl
from actorrl.envs import riverswim
from actorrl.runtime import messages as msg
from actorrl.runtime.clock import VirtualClock, WallClock
from actorrl.runtime.transport import QueueTransport
from actorrl.runtime.transport.base import Transport
from actorrl.runtime.transport.mailbox import Mailbox


async def test_mailbox_delivers_in_order_and_wakes_its_consumer():
    box: Mailbox[int] = Mailbox()
    consumer = asyncio.create_task(box.get())
    await asyncio.sleep(0)
    assert not consumer.done()
    box.put(1)
    assert await consumer == 1
    for i in range(5):
        box.put(i)
    assert [await box.get() for _ in range(5)] == [0, 1, 2, 3, 4]


async def test_mailbox_poll_takes_only_what_was_delivered():
    box: Mailbox[int] = Mailbox()
    assert box.poll() is None
    consumer = asyncio.create_task(box.get())
    await asyncio.sleep(0)
    assert box.poll() is None and not consumer.done()  # a poll does not steal the wait
    box.put(1)
    box.put(2)
    assert box.poll() == 1  # in order, taken: the waiting get has the next one
    assert await consumer == 2
    assert box.poll() is None and len(box) == 0


async def test_the_queue_transport_polls_its_coordinator_mailbox():
    transport = QueueTransport(2)
    poll = transport.coordinator_poller()
    assert poll() is None
    await transport.to_coordinator(msg.SyncRequest(0, 1, 2.0))
    assert poll() == msg.SyncRequest(0, 1, 2.0) and poll() is None


async def test_the_queue_transports_poster_sends_and_counts_as_to_coordinator_does():
    posted, awaited = QueueTransport(2), QueueTransport(2)
    post = posted.agent_poster()
    assert post is not None
    for message, size in ((msg.SyncRequest(0, 1, 2.0), None), (msg.Progress(0, 1, 3.0), None),
                          (msg.Counts(0, 1, 2, [[0, 1, 0, 2]], [[0, 1]], [1.0]), 57)):
        post(message, size)  # no coroutine: delivered at once
        await awaited.to_coordinator(message, size)
        assert posted.coordinator_poller()() == message
        assert awaited.coordinator_poller()() == message
    assert posted.accounting.messages == awaited.accounting.messages
    assert posted.accounting.bytes == awaited.accounting.bytes
    assert posted.accounting.control_messages == awaited.accounting.control_messages == {
        "progress": 1}


def test_agents_that_await_their_sends_run_the_same_as_agents_that_post(monkeypatch):
    mdp = riverswim(6)
    posting = actorrl.simulate(mdp, agents=3, horizon=1500, seed=4, engine="actors")
    monkeypatch.setattr(QueueTransport, "agent_poster", Transport.agent_poster)  # None
    assert QueueTransport(1).agent_poster() is None
    awaiting = actorrl.simulate(mdp, agents=3, horizon=1500, seed=4, engine="actors")
    assert awaiting.exact_times() == posting.exact_times()
    np.testing.assert_array_equal(awaiting.policies, posting.policies)
    np.testing.assert_array_equal(awaiting.regret, posting.regret)
    assert awaiting.messages == posting.messages and awaiting.bytes == posting.bytes
    assert awaiting.control_messages == posting.control_messages


async def test_mailbox_refuses_a_second_consumer():
    box: Mailbox[int] = Mailbox()
    first = asyncio.create_task(box.get())
    await asyncio.sleep(0)
    with pytest.raises(RuntimeError, match="single consumer"):
        await box.get()
    box.put(7)
    assert await first == 7


async def test_queue_transport_counts_messages_and_wire_bytes():
    transport = QueueTransport(3)
    policy = msg.Policy(0, 0.0, [0, 1], [[0, 0], [0, 0]])
    await transport.broadcast([0, 1, 2], policy)
    await transport.to_coordinator(msg.SyncRequest(0, 2, 4.0))
    await transport.to_agent(1, msg.Advance(0, 5.0))
    assert [await transport.agent_inbox(i) for i in range(3)] == [policy] * 3
    assert await transport.agent_inbox(1) == msg.Advance(0, 5.0)
    assert await transport.coordinator_inbox() == msg.SyncRequest(0, 2, 4.0)
    accounting = transport.accounting
    assert accounting.messages == {"policy": 3, "sync_request": 1}
    assert accounting.bytes["policy"] == 3 * len(msg.encode(policy))
    assert accounting.bytes["sync_request"] == len(msg.encode(msg.SyncRequest(0, 2, 4.0)))
    assert accounting.control_messages == {"advance": 1}


async def test_virtual_clock_never_sleeps(monkeypatch):
    async def forbidden(delay):
        raise AssertionError("slept")

    monkeypatch.setattr(asyncio, "sleep", forbidden)
    clock = VirtualClock()
    await clock.wait_until(1e9)
    assert clock.now == 1e9


async def test_wall_clock_waits_the_scaled_remaining_time(monkeypatch):
    waited: list[float] = []

    async def record(delay):
        waited.append(delay)

    monkeypatch.setattr(asyncio, "sleep", record)
    monkeypatch.setattr("time.monotonic", lambda: 100.0)
    clock = WallClock(seconds_per_unit=0.01, start=99.0)
    assert clock.now == pytest.approx(100.0)
    await clock.wait_until(150.0)  # 1.5 s after start, 0.5 s from now
    await clock.wait_until(10.0)  # already past: no wait
    assert waited == [pytest.approx(0.5)]
    with pytest.raises(ValueError, match="seconds_per_unit"):
        WallClock(0.0)


async def test_a_cancelled_get_leaves_the_mailbox_usable():
    box: Mailbox[int] = Mailbox()
    with pytest.raises(TimeoutError):
        await asyncio.wait_for(box.get(), 0)
    box.put(3)
    assert await box.get() == 3


async def test_uploads_are_sized_in_batches_exactly():
    """Uploads are counted at once and sized later, many together: ``bytes`` is the
    sum of their encodings whenever it is read, before and after a full batch."""
    transport = QueueTransport(2)
    rng = np.random.default_rng(0)
    sent = []
    for k in range(transport.accounting.PENDING + 5):
        rows = np.column_stack([rng.integers(0, 9, (k % 4, 3)), rng.integers(1, 10**k % 997 + 2,
                                                                             k % 4)])
        upload = msg.Counts(k, k % 2, int(rows[:, 3].sum()), rows, rows[:, :2].copy(),
                            rng.random(k % 4) * 10.0 ** (k % 7))
        await transport.to_coordinator(upload)
        sent.append(upload)
        if k in (0, 7, transport.accounting.PENDING - 1):
            assert transport.accounting.bytes["counts"] == sum(map(len, map(msg.encode, sent)))
    assert transport.accounting.messages["counts"] == len(sent)
    assert transport.accounting.bytes["counts"] == sum(len(msg.encode(m)) for m in sent)


async def test_byte_counts_keep_the_kinds_in_their_order_of_sending():
    transport = QueueTransport(1)
    await transport.to_coordinator(msg.Counts(0, 0, 1, [(0, 0, 1, 1)], [(0, 0)], [0.5]))
    await transport.to_coordinator(msg.SyncRequest(0, 0, 2.0))
    assert list(transport.accounting.bytes) == ["counts", "sync_request"]


def test_a_mailbox_serves_a_consumer_on_a_later_event_loop():
    """The mailbox keeps its consumer's loop; once that loop is closed, a wait on a new
    loop uses the new one."""
    box: Mailbox[int] = Mailbox()

    async def take() -> int:
        asyncio.get_running_loop().call_soon(box.put, 7)
        return await box.get()

    assert asyncio.run(take()) == 7
    assert asyncio.run(take()) == 7
