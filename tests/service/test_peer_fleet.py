"""A real fleet of gossip peers on loopback under attack: forged and malformed posts are
refused, and the run still ends exactly as ``simulate(mode="gossip")``."""

from __future__ import annotations

import asyncio
import socket

import aiohttp
import numpy as np
from service_support import TOKEN, small_plan

import actorrl
from actorrl.envs import riverswim
from actorrl.runtime import messages as msg
from actorrl.service import peer as peer_service
from actorrl.service.peer_protocol import Reached

RING = {0: [1, 2], 1: [0, 2], 2: [0, 1]}
LINE = {0: [1], 1: [0, 2], 2: [1]}


def free_ports(count: int) -> list[int]:
    ports = []
    for _ in range(count):
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            ports.append(s.getsockname()[1])
    return ports


def urls(ports: list[int], graph: dict[int, list[int]], index: int) -> dict[int, str]:
    return {j: f"http://127.0.0.1:{ports[j]}" for j in graph[index]}


def fleet(plan, ports, graph, seconds_per_unit=2e-4):
    return [asyncio.ensure_future(peer_service.run_peer(
        plan, i, ("127.0.0.1", ports[i]), urls(ports, graph, i), TOKEN, seconds_per_unit))
        for i in range(plan.agents)]


async def post_gossip(port: int, sender: int, message, receiver: int = 0,
                      token: str = TOKEN) -> tuple[int, dict]:
    """POST ``message`` to peer ``receiver`` on ``port`` as neighbour ``sender``, signed
    for that link with ``token``'s key (what a token holder can do); retried until the
    peer listens."""
    body = peer_service.encode(message)
    key = peer_service.link_key(token, sender, receiver)
    headers = {peer_service.SENDER_HEADER: str(sender),
               peer_service.SIGNATURE_HEADER: peer_service.sign(key, body)}
    async with aiohttp.ClientSession() as session:
        for _ in range(500):
            try:
                async with session.post(f"http://127.0.0.1:{port}/v1/gossip", data=body,
                                        headers=headers) as reply:
                    return reply.status, await reply.json()
            except aiohttp.ClientConnectionError:
                await asyncio.sleep(0.01)
    raise AssertionError(f"no peer listens on {port}")


def expected(plan):
    return actorrl.simulate(riverswim(6), agents=plan.agents, horizon=plan.horizon,
                            seed=plan.seed, engine="actors", mode="gossip", topology="ring")


def assert_equals_simulate(summaries, res):
    assert [s["digest"] for s in summaries] == res.details["peer_digests"]
    assert [s["steps"] for s in summaries] == res.steps.tolist()
    assert [s["rounds"] for s in summaries] == [res.sync_rounds] * len(summaries)
    assert [s["triggers"] for s in summaries] == res.triggers.tolist()
    for summary in summaries:
        np.testing.assert_array_equal([0.0, *summary["sync_times"]], res.sync_times)
    for summary, regret in zip(summaries, res.regret, strict=True):
        np.testing.assert_allclose(summary["regret_curve"], regret, rtol=0, atol=1e-9)


async def run_attacked(plan, graph, attack):
    """Run the fleet while ``attack(ports)`` posts at it; the attack's answers and the
    peers' summaries (within 60 s: nothing may hang)."""
    ports = free_ports(plan.agents)
    tasks = fleet(plan, ports, graph)
    answers = await attack(ports)
    summaries = await asyncio.wait_for(asyncio.gather(*tasks), 60)
    return answers, summaries


async def test_a_forged_count_of_two_to_the_64_minus_one_is_refused():
    plan = small_plan(agents=3, horizon=300.0)
    huge = 2**64 - 1
    forged = msg.Counts(0, 2, huge, [(0, 1, 1, huge)], [(0, 1)], [0.0])

    async def attack(ports):
        return [await post_gossip(ports[0], 1, forged)]

    answers, summaries = await run_attacked(plan, RING, attack)
    (status, payload), = answers
    assert 400 <= status < 500 and payload["status"] == status, payload
    assert_equals_simulate(summaries, expected(plan))


async def test_forged_counts_for_another_peer_are_refused_and_the_digests_agree():
    plan = small_plan(agents=3, horizon=300.0)
    forged = msg.Counts(0, 2, 2, [(0, 1, 1, 2)], [(0, 1)], [2.0])

    async def attack(ports):
        return [await post_gossip(ports[0], 1, forged)]

    answers, summaries = await run_attacked(plan, RING, attack)
    (status, payload), = answers
    assert 400 <= status < 500, payload
    assert len({s["digest"] for s in summaries}) == 1
    assert_equals_simulate(summaries, expected(plan))


async def test_a_sync_request_for_epoch_ten_to_the_nine_is_refused_and_nothing_hangs():
    plan = small_plan(agents=3, horizon=300.0)

    async def attack(ports):
        return [await post_gossip(ports[0], 1, msg.SyncRequest(10**9, 1, 5.0))]

    answers, summaries = await run_attacked(plan, RING, attack)
    (status, payload), = answers
    assert status == 409 and "epoch" in payload["error"], payload
    assert_equals_simulate(summaries, expected(plan))


async def test_a_forged_end_of_a_peer_is_refused_and_nothing_hangs():
    """Peer 1 tells peer 0 that peer 0 itself is done at the horizon, and peer 2 (no
    neighbour of 0 on the line) posts its own end straight to peer 0: both refused."""
    plan = small_plan(agents=3, horizon=300.0)

    async def attack(ports):
        end = plan.horizon
        return [await post_gossip(ports[0], 1, Reached(0, 0, end)),
                await post_gossip(ports[0], 2, Reached(0, 2, end))]

    answers, summaries = await run_attacked(plan, LINE, attack)
    (mine, payload), (stranger, other) = answers
    assert mine == 409 and "did not send" in payload["error"], payload
    assert stranger == 403 and "not a neighbour" in other["error"], other
    assert_equals_simulate(summaries, expected(plan))
