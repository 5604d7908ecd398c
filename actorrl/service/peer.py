"""A gossip peer process over HTTP: dist-UCRL with no server, across real processes.

Each process is one :class:`~actorrl.runtime.gossip.Peer` (the same flooding, merging and
synchronising code as the simulated gossip mode) stepping its environment on the wall
clock. Neighbours exchange the peer messages by POSTing them to ``/v1/gossip``; a peer
floods a ``Done`` message once its steps reach the horizon, and leaves when every peer is
done and no sync is in flight. In wall-clock time a pause lands when its message
arrives, so runs are not bit-reproducible, but every peer holds the same policy and
statistics after every round.
"""

from __future__ import annotations

import asyncio
import hmac

import aiohttp
import msgspec
import numpy as np
from aiohttp import web

from actorrl.runtime import messages as msg
from actorrl.runtime.clock import WallClock
from actorrl.runtime.gossip import FLOOD, Aggregate, Peer, _digest
from actorrl.runtime.plan import RunPlan
from actorrl.service.api import Invalid, check_counts, check_time


class Done(msg.Message, frozen=True):
    """A peer's steps reached the horizon (flooded once)."""

    KIND = "done"
    agent: int


class GossipPost(msgspec.Struct, frozen=True):
    sender: int
    message: msg.SyncRequest | msg.Counts | Aggregate | Done


class PeerError(RuntimeError):
    """A neighbour refused this peer's messages or could not be reached."""


def check_gossip(message: msg.Message, plan: RunPlan) -> None:
    """Semantic checks of a flooded message against the run (raise :class:`Invalid`)."""
    if isinstance(message, Aggregate):
        raise Invalid(422, "HTTP peers flood: spanning-tree aggregates are not accepted")
    if not 0 <= message.agent < plan.agents:
        raise Invalid(422, f"agent {message.agent} is outside 0..{plan.agents - 1}")
    if isinstance(message, msg.SyncRequest | msg.Counts) and message.epoch < 0:
        raise Invalid(422, f"epoch must be >= 0, got {message.epoch}")
    if isinstance(message, msg.SyncRequest):
        check_time(message.time, plan.horizon)
    elif isinstance(message, msg.Counts):
        check_counts(message, plan.n_states, plan.n_actions)


def _error(status: int, text: str) -> web.Response:
    return web.json_response({"error": text, "status": status}, status=status)


def peer_app(peer: Peer, plan: RunPlan, neighbors: dict[int, str], token: str,
             inbox: asyncio.Queue) -> web.Application:
    """The peer's HTTP face: ``POST /v1/gossip`` from its neighbours (queued on ``inbox``
    once checked) and ``GET /v1/status``; both need the fleet's bearer token."""

    def refusal(request: web.Request) -> web.Response | None:
        header = request.headers.get("Authorization", "")
        if not header.startswith("Bearer "):
            return _error(401, "missing bearer token")
        if not hmac.compare_digest(header[7:].encode(), token.encode()):
            return _error(403, "wrong bearer token")
        return None

    async def receive(request: web.Request) -> web.Response:
        if (refused := refusal(request)) is not None:
            return refused
        try:
            post = msgspec.json.decode(await request.read(), type=GossipPost)
        except msgspec.ValidationError as exc:
            return _error(422, f"invalid gossip message: {exc}")
        except msgspec.DecodeError as exc:
            return _error(400, f"malformed JSON: {exc}")
        if post.sender not in neighbors:
            return _error(409, f"peer {post.sender} is not a neighbour of peer {peer.index}: "
                               "give both peers each other in --peers")
        try:
            check_gossip(post.message, plan)
        except Invalid as exc:
            return _error(exc.status, str(exc))
        inbox.put_nowait((post.sender, post.message))
        return web.json_response({"ok": True})

    async def status(request: web.Request) -> web.Response:
        if (refused := refusal(request)) is not None:
            return refused
        return web.json_response({"peer": peer.index, "epoch": peer.epoch,
                                  "rounds": len(peer.policies), "digest": _digest(peer)})

    app = web.Application(client_max_size=1 << 20)
    app.add_routes([web.post("/v1/gossip", receive), web.get("/v1/status", status)])
    return app


def make_peer(plan: RunPlan, index: int, neighbors: dict[int, str]) -> Peer:
    """Peer ``index`` of the run, flooding to ``neighbors``."""
    scale, share = plan.trigger(index)
    return Peer(index, plan.environment(), plan.seed, plan.duration_kind, plan.speeds[index],
                plan.sigma, scale, share, np.array(plan.checkpoints),
                neighbors=tuple(sorted(neighbors)), parent=-1, children=[],
                agents=plan.agents, broadcast=FLOOD,
                max_evi_iterations=plan.max_evi_iterations, horizon=plan.horizon,
                grid=plan.grid)


async def run_peer(plan: RunPlan, index: int, listen: tuple[str, int],
                   neighbors: dict[int, str], token: str, seconds_per_unit: float,
                   tick: float = 0.002) -> dict:
    """Serve as peer ``index`` until the whole fleet is done; returns a summary.

    Raises :class:`PeerError` when a neighbour refuses its messages or stays unreachable.
    """
    peer = make_peer(plan, index, neighbors)
    inbox: asyncio.Queue[tuple[int, msg.Message]] = asyncio.Queue()
    app = peer_app(peer, plan, neighbors, token, inbox)
    runner = web.AppRunner(app, access_log=None)
    await runner.setup()
    await web.TCPSite(runner, *listen).start()
    session = aiohttp.ClientSession(headers={"Authorization": f"Bearer {token}"})
    sends: set[asyncio.Task] = set()

    async def post(dst: int, message: msg.Message) -> None:
        body = msgspec.json.encode(GossipPost(index, message), enc_hook=msg.encode_hook)
        for attempt in range(200):  # neighbours may still be starting
            try:
                async with session.post(f"{neighbors[dst]}/v1/gossip", data=body) as reply:
                    if reply.status == 200:
                        return
                    raise PeerError(f"peer {dst} at {neighbors[dst]} refused a message: "
                                    f"{await reply.text()}")
            except (aiohttp.ClientConnectionError, OSError):
                await asyncio.sleep(min(1.0, 0.01 * 2**attempt))
        raise PeerError(f"peer {dst} at {neighbors[dst]} is unreachable: is it running, "
                        "and is its address in --peers right?")

    failures: list[BaseException] = []

    def sent(task: asyncio.Task) -> None:
        sends.discard(task)
        if not task.cancelled() and task.exception() is not None:
            failures.append(task.exception())

    def flush() -> None:
        for dst, message in peer.outbox:
            task = asyncio.ensure_future(post(dst, message))
            sends.add(task)
            task.add_done_callback(sent)
        peer.outbox.clear()

    done: set[int] = set()
    later: list[tuple[int, msg.Message]] = []  # traffic of epochs this peer has not reached
    clock = WallClock(seconds_per_unit)
    peer.synchronize()
    peer._new_epoch(peer.epoch)
    finished_steps = False
    try:
        while True:
            if failures:
                raise failures[0]
            now = min(plan.horizon, clock.now)
            at = plan.grid.floor(now)  # the peer counts time in ticks of the run's grid
            if peer.stop is None and not finished_steps:
                peer.advance(at)
                if peer.trigger_time is not None and peer.trigger_time < peer.horizon_ticks:
                    peer.emit_trigger(peer.trigger_time)
                elif now >= plan.horizon:
                    finished_steps = True
                    done.add(index)
                    for v in neighbors:
                        peer.outbox.append((v, Done(index)))
            pending, later = later, []
            while not inbox.empty():
                pending.append(inbox.get_nowait())
            for sender, message in pending:
                if isinstance(message, Done):
                    if message.agent not in done:
                        done.add(message.agent)
                        peer.outbox.extend((v, message) for v in neighbors if v != sender)
                elif message.epoch > peer.epoch:
                    later.append((sender, message))
                elif message.epoch == peer.epoch:
                    peer.receive(sender, message, max(peer.time, at))
            flush()
            if peer.stop is not None and peer.synced:
                peer.synchronize()
                peer._new_epoch(peer.epoch)
                continue
            if len(done) == plan.agents and peer.stop is None and not later:
                break
            await asyncio.sleep(tick)
        await asyncio.gather(*sends)
        report = peer.finish()
    finally:
        for task in sends:
            task.cancel()
        await session.close()
        await runner.cleanup()
    return {"peer": index, "rounds": len(peer.policies), "steps": report.steps,
            "regret": report.regret[-1], "digest": _digest(peer)}
