"""A gossip peer process over HTTP: dist-UCRL with no server, across real processes.

Each process is one :class:`~actorrl.runtime.gossip.Peer` (the same cutting, merging and
synchronising code as the simulated gossip mode) stepping its environment on the wall
clock, with a :class:`~actorrl.service.peer_protocol.Ledger` that fixes every epoch's
pause exactly where the simulated gossip mode puts it and checks every message before it
touches any state. Neighbours POST the messages to ``/v1/gossip``, each post signed with
the key of its link (an HMAC of the body), so a post is bound to the link it arrives on.
A run ends exactly as ``simulate(..., mode="gossip")`` with zero latency: the same
policies, pooled counts, steps, triggers and regret at every peer.
"""

from __future__ import annotations

import asyncio
import hashlib
import hmac
import time

import aiohttp
import msgspec
from aiohttp import web

from actorrl.learn import registry
from actorrl.runtime import messages as msg
from actorrl.runtime.clock import WallClock
from actorrl.runtime.gossip import FLOOD, Peer, _digest
from actorrl.runtime.plan import RunPlan
from actorrl.service.api import Invalid
from actorrl.service.membership import same_secret
from actorrl.service.peer_protocol import GossipMessage, Ledger, Snapshot

SENDER_HEADER = "X-Gossip-From"
SIGNATURE_HEADER = "X-Gossip-Signature"
_decoder = msgspec.json.Decoder(GossipMessage)


class PeerError(RuntimeError):
    """A neighbour refused this peer's messages or could not be reached."""


def link_key(token: str, sender: int, receiver: int) -> bytes:
    """The secret of the directed link ``sender -> receiver``, derived from the token."""
    return hmac.new(token.encode(), f"actorrl gossip link {sender}->{receiver}".encode(),
                    hashlib.sha256).digest()


def sign(key: bytes, body: bytes) -> str:
    """The signature of a post's body on a link (hex HMAC-SHA256)."""
    return hmac.new(key, body, hashlib.sha256).hexdigest()


def encode(message: msg.Message | Snapshot) -> bytes:
    return msgspec.json.encode(message, enc_hook=msg.encode_hook)


def _error(status: int, text: str) -> web.Response:
    return web.json_response({"error": text, "status": status}, status=status)


def peer_app(ledger: Ledger, neighbors: dict[int, str], token: str) -> web.Application:
    """The peer's HTTP face: ``POST /v1/gossip`` from its neighbours (signed per link,
    checked, then applied) and ``GET /v1/status`` (bearer token)."""
    peer = ledger.peer
    keys = {v: link_key(token, v, peer.index) for v in neighbors}

    async def receive(request: web.Request) -> web.Response:
        sender_text = request.headers.get(SENDER_HEADER)
        signature = request.headers.get(SIGNATURE_HEADER)
        if sender_text is None or signature is None:
            return _error(401, f"a gossip post needs the {SENDER_HEADER} and "
                               f"{SIGNATURE_HEADER} headers (the link's HMAC of the body)")
        if not sender_text.isdigit() or int(sender_text) not in keys:
            return _error(403, f"{sender_text!r} is not a neighbour of peer {peer.index}: "
                               "give both peers each other in --peers")
        sender = int(sender_text)
        body = await request.read()
        if not same_secret(signature, sign(keys[sender], body)):
            return _error(403, f"wrong signature for the link {sender} -> {peer.index}: "
                               "is the token the fleet's?")
        try:
            message = _decoder.decode(body)
        except msgspec.ValidationError as exc:
            return _error(422, f"invalid gossip message: {exc}")
        except msgspec.DecodeError as exc:
            return _error(400, f"malformed JSON: {exc}")
        try:
            new = ledger.accept(sender, message)
        except Invalid as exc:
            return _error(exc.status, str(exc))
        return web.json_response({"ok": True, "duplicate": not new})

    def refusal(request: web.Request) -> web.Response | None:
        header = request.headers.get("Authorization", "")
        if not header.startswith("Bearer "):
            return _error(401, "missing bearer token")
        if not same_secret(header[7:], token):
            return _error(403, "wrong bearer token")
        return None

    async def status(request: web.Request) -> web.Response:
        if (refused := refusal(request)) is not None:
            return refused
        return web.json_response({"peer": peer.index, "epoch": ledger.epoch,
                                  "rounds": len(peer.policies), "digest": _digest(peer)})

    async def snapshot(request: web.Request) -> web.Response:
        if (refused := refusal(request)) is not None:
            return refused
        return web.Response(body=encode(ledger.snapshot()), content_type="application/json")

    app = web.Application(client_max_size=1 << 20)
    app.add_routes([web.post("/v1/gossip", receive), web.get("/v1/status", status),
                    web.get("/v1/snapshot", snapshot)])
    return app


async def fetch_snapshots(session: aiohttp.ClientSession, neighbors: dict[int, str],
                          token: str) -> dict[int, Snapshot]:
    """The snapshots of the neighbours that answer (the others are left out)."""
    async def one(v: int) -> tuple[int, Snapshot | None]:
        try:
            async with session.get(f"{neighbors[v]}/v1/snapshot",
                                   headers={"Authorization": f"Bearer {token}"},
                                   timeout=aiohttp.ClientTimeout(total=10)) as reply:
                if reply.status != 200:
                    raise PeerError(f"peer {v} at {neighbors[v]} refused its snapshot: "
                                    f"{await reply.text()}")
                return v, msgspec.json.decode(await reply.read(), type=Snapshot)
        except (TimeoutError, aiohttp.ClientConnectionError, OSError):
            return v, None

    answers = await asyncio.gather(*(one(v) for v in neighbors))
    return {v: snap for v, snap in answers if snap is not None}


def make_peer(plan: RunPlan, index: int, neighbors: dict[int, str]) -> Peer:
    """Peer ``index`` of the run, flooding to ``neighbors``, with its first policy."""
    scale, share = plan.trigger(index)
    peer = Peer(index, plan.environment(), plan.seed, plan.duration_kind,
                plan.speeds[index], plan.sigma, scale, share, plan.checkpoint_ticks(),
                neighbors=tuple(sorted(neighbors)), parent=-1, children=[],
                agents=plan.agents, broadcast=FLOOD,
                max_evi_iterations=plan.max_evi_iterations,
                learner=registry.get(plan.learner), learner_params=plan.learner_params,
                horizon=plan.horizon, grid=plan.grid)
    peer.synchronize()
    peer._new_epoch(peer.epoch)
    return peer


async def restore(ledger: Ledger, session: aiohttp.ClientSession,
                  neighbors: dict[int, str], token: str, patience: float) -> None:
    """Rebuild a lost peer from its neighbours' snapshots (the earliest epoch's history,
    then every neighbour's messages)."""
    deadline = time.monotonic() + patience
    while not (snapshots := await fetch_snapshots(session, neighbors, token)):
        if time.monotonic() > deadline:
            raise PeerError("no neighbour answered for its snapshot: is the fleet running, "
                            "and are the addresses in --peers right?")
        await asyncio.sleep(0.5)
    source = min(snapshots, key=lambda v: snapshots[v].epoch)
    try:
        ledger.restore(snapshots[source])
    except ValueError as exc:
        raise PeerError(f"cannot restore from peer {source}: {exc}") from None
    for v, snapshot in snapshots.items():
        ledger.absorb(v, snapshot)


async def run_peer(plan: RunPlan, index: int, listen: tuple[str, int],
                   neighbors: dict[int, str], token: str, seconds_per_unit: float,
                   tick: float = 0.002, patience: float = 180.0,
                   replace: bool = False) -> dict:
    """Serve as peer ``index`` until the run is over; returns a summary. ``replace``:
    take over a lost peer ``index`` of a running fleet, restored from its neighbours.

    Raises :class:`PeerError` when a neighbour refuses its messages, stays unreachable,
    or answers "too early" for ``patience`` seconds.
    """
    peer = make_peer(plan, index, neighbors)
    ledger = Ledger(plan, peer)
    session = aiohttp.ClientSession()
    if replace:
        try:
            await restore(ledger, session, neighbors, token, patience)
        except BaseException:
            await session.close()
            raise
    runner = web.AppRunner(peer_app(ledger, neighbors, token), access_log=None)
    await runner.setup()
    await web.TCPSite(runner, *listen).start()
    keys = {v: link_key(token, index, v) for v in neighbors}
    sends: set[asyncio.Task] = set()
    failures: list[BaseException] = []

    async def post(dst: int, message: msg.Message) -> None:
        body = encode(message)
        headers = {SENDER_HEADER: str(index), SIGNATURE_HEADER: sign(keys[dst], body)}
        url = f"{neighbors[dst]}/v1/gossip"
        attempt, deadline = 0, time.monotonic() + patience
        while attempt < 200:
            try:
                async with session.post(url, data=body, headers=headers) as reply:
                    if reply.status == 200:
                        return
                    if reply.status != 425 or time.monotonic() > deadline:
                        raise PeerError(f"peer {dst} at {neighbors[dst]} refused a message: "
                                        f"{await reply.text()}")
                await asyncio.sleep(tick)  # 425: it has not fixed the pause yet
            except (aiohttp.ClientConnectionError, OSError):
                if ledger.over:
                    return  # a neighbour that left had everything: the run was over
                await asyncio.sleep(min(1.0, 0.01 * 2**attempt))
                attempt += 1
        raise PeerError(f"peer {dst} at {neighbors[dst]} is unreachable: is it running, "
                        "and is its address in --peers right?")

    def sent(task: asyncio.Task) -> None:
        sends.discard(task)
        if not task.cancelled() and (error := task.exception()) is not None:
            failures.append(error)

    def flush() -> None:
        for dst, message in peer.outbox:
            task = asyncio.ensure_future(post(dst, message))
            sends.add(task)
            task.add_done_callback(sent)
        peer.outbox.clear()

    # a replacement's clock starts where its epoch starts
    clock = WallClock(seconds_per_unit,
                      time.monotonic() - plan.grid.time(ledger.round.start) * seconds_per_unit)
    seen, since = (ledger.epoch, ledger.tau), time.monotonic()
    pulled = since
    try:
        while True:
            if failures:
                raise failures[0]
            ledger.step(clock.now)
            flush()
            if ledger.over:
                break
            if peer.synced:
                ledger.next_epoch()
                continue
            now = time.monotonic()
            if (ledger.epoch, ledger.tau) != seen:
                seen, since = (ledger.epoch, ledger.tau), now
            elif now > since + patience:
                raise PeerError(f"no progress in epoch {ledger.epoch} for {patience:g} s: "
                                f"waiting for peers {ledger.waiting_for()}; are they all "
                                "running, and is the graph of --peers connected?")
            elif replace and now > pulled + 0.5:
                # messages sent to the lost process are gone: ask the neighbours again
                for v, snapshot in (await fetch_snapshots(session, neighbors, token)).items():
                    ledger.absorb(v, snapshot)
                pulled = now
            await asyncio.sleep(tick)
        while sends:  # deliver what is still in flight (forwarded reports of the end)
            await asyncio.wait(set(sends))
            if failures:
                raise failures[0]
        report = peer.finish()
    finally:
        for task in sends:
            task.cancel()
        await session.close()
        await runner.cleanup()
    return {"peer": index, "rounds": len(peer.policies), "steps": report.steps,
            "triggers": report.triggers, "regret": report.regret[-1],
            "regret_curve": report.regret, "pseudo_regret": report.pseudo_regret,
            "sync_times": plan.grid.times(ledger.sync_times).tolist(), "digest": _digest(peer)}
