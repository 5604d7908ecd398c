"""The coordinator as an aiohttp service: agents join, receive their events, POST their
messages; the coordinator actor runs once the fleet is complete.

A join hands the agent a key that its later requests send (``X-Agent-Key``): nobody else
can speak for it. A join naming the id of an agent whose process went silent takes its
slot over: the new process gets the agent's position after its last acknowledged upload
and the events since, and continues the same trajectory.

Every request is authenticated with the run's bearer token (401 without one, 403 for a
wrong one; tokens are never logged) and validated completely before anything changes:
malformed JSON 400, content the served OpenAPI document excludes 422, conflicts with the
run (its state, the event a message answers, the steps its agent can have made) 409,
bodies over the cap 413, limits 429, each with a JSON error. Uploads are idempotent per
(agent, epoch), and every message per (agent, answered event, kind); a progress answering
an event sent before a restart is moot (acknowledged, not delivered: the restarted
coordinator asks again). With a state file, each upload is persisted before it is
acknowledged and the coordinator's state at every sync, so a killed coordinator restarted
on the same file resumes and loses no acknowledged sample; at the end of the run the final
stops are persisted before the Finish events go out and each report before it is
acknowledged, so a coordinator restarted then sends the same Finish to the agents it has
no report of and needs nothing from those that have exited. An agent declared lost is
stored as lost at once: a restarted coordinator does not take it back.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import os
import signal
import time
from collections import Counter
from pathlib import Path
from typing import TYPE_CHECKING

import msgspec
from aiohttp import WSMsgType, web

from actorrl.runtime import messages as msg
from actorrl.runtime.coordinator import lost_so_far
from actorrl.runtime.plan import RunPlan
from actorrl.runtime.transport.base import Accounting
from actorrl.runtime.transport.http import Envelope, HttpServerTransport
from actorrl.service import api, live
from actorrl.service.bounds import agent_bounds
from actorrl.service.grants import Grants
from actorrl.service.limits import AgentSlots, RateLimit, quiet_bad_requests
from actorrl.service.membership import AGENT_KEY, Membership, same_secret
from actorrl.service.store import StateStore

if TYPE_CHECKING:
    from actorrl.result import SimulationResult

MAX_BODY = 1 << 20
KILL_AFTER_CUT = "ACTORRL_FAULT_KILL_AFTER_CUT"  # an epoch: die once its cut is saved
HOLD_SECONDS = 2.0  # a slot's holder is live while connected or heard from this recently
RESTART_SEQ = 1_000_000_000  # event numbers of the n-th restart start at n * RESTART_SEQ
QUERY_PARAMETERS = {"/v1/events": {"agent", "after", "timeout"}, "/v1/ws": {"agent", "after"}}


class CoordinatorService:
    """One run's coordinator behind the HTTP API."""

    max_poll = 60.0  # the longest long poll (seconds) a request may ask for
    polls_per_agent = 4  # concurrent long polls of one agent
    sockets_per_agent = 2  # concurrent WebSockets of one agent

    def __init__(self, plan: RunPlan, token: str, state: str | Path | None = None,
                 agent_timeout: float | None = None, hold_seconds: float = HOLD_SECONDS
                 ) -> None:
        if not token:
            raise ValueError("a bearer token is required: pass --token or let serve make one")
        self.plan = plan
        self.token = token
        self.hold_seconds = hold_seconds
        self.transport = HttpServerTransport(plan.agents, protocol=not plan.interleaved)
        self.coordinator = plan.coordinator(self.transport, agent_timeout)
        self.store = StateStore(state) if state is not None else None
        self.joined: set[int] = set()
        self.once: set[tuple[int, int, str]] = set()  # (agent, epoch, kind) of one-offs
        self.last_seen: dict[int, float] = {}
        self.connected: set[int] = set()
        self.sockets: set[web.WebSocketResponse] = set()
        self.replies: set[tuple[int, int, str]] = set()
        self.uploads: set[tuple[int, int]] = set()
        self.agent_accounting = api_counters()
        self.task: asyncio.Task | None = None
        self.result: SimulationResult | None = None
        self.error: Exception | None = None
        self.done = asyncio.Event()
        self.restarts = 0
        self.resume: dict | None = None
        self.round_seconds: list[float] = []  # wall time from a cut to the next policy
        self._cut_at: float | None = None
        self.coordinator.on_cut = self._cut
        self.coordinator.on_sync = self._synced
        self.coordinator.on_finish = self._finishing
        self.coordinator.on_lose = self._lost
        self.lost_before: set[int] = set()  # declared lost before a restart
        if self.store is not None:
            self._load(self.store)
        stored: list[msg.Report] = self.resume["reports"] if self.resume is not None else []
        for report in stored:  # received before the restart: a report sent again is moot
            self.once.add((report.agent, -1, report.KIND))
        self.members = Membership(plan, self.store)
        self.keys, self.replacements = self.members.keys, self.members.replacements
        self.joined.update(self.keys)  # after a restart the members rejoin with their keys
        self.live = live.FleetMonitor(plan, self.coordinator, resumed=self.resume is not None)
        for report in stored:
            self.live.reports[report.agent] = report
            self.live.time[report.agent] = plan.horizon

    # -- durable state ---------------------------------------------------------------------
    def _load(self, store: StateStore) -> None:
        saved = store.get("plan")
        mine = msgspec.json.encode(self.plan).decode()
        if saved is not None and saved != mine:
            raise ValueError(f"state file {store.path} belongs to another run: use a new "
                             "file, or the scenario it was made with")
        store.put("plan", mine)
        self.restarts = int(store.get("restarts", "-1")) + 1
        store.put("restarts", str(self.restarts))
        self.transport.next_seq = [self.restarts * RESTART_SEQ + 1] * self.plan.agents
        snapshot = store.snapshot(self.plan.n_states, self.plan.n_actions)
        if snapshot is not None:
            snapshot["uploads"] = store.uploads(snapshot["epoch"])
            snapshot["cut"] = store.cut(snapshot["epoch"])
            snapshot["end"] = store.end(snapshot["epoch"])
            snapshot["reports"] = store.reports() if snapshot["end"] is not None else []
            snapshot["lost"] = store.lost()
            self.resume = snapshot
            self.lost_before = {entry["agent"] for entry in lost_so_far(snapshot)}

    def _cut(self, epoch: int, stops: dict[int, float]) -> None:
        self._cut_at = time.perf_counter()
        if self.store is not None:
            self.store.save_cut(epoch, stops)
            if os.environ.get(KILL_AFTER_CUT) == str(epoch):  # fault injection (tests)
                os.kill(os.getpid(), signal.SIGKILL)

    def _finishing(self, epoch: int, stops: dict[int, float]) -> None:
        """The run ends in ``epoch`` with these stops: stored before the Finish events."""
        if self.store is not None:
            self.store.save_end(epoch, stops, self.coordinator.log.lost)

    def _lost(self, lost: list[dict]) -> None:
        """Agents were declared lost: stored at once (a restart keeps them lost)."""
        if self.store is not None:
            self.store.save_lost(lost)

    def _synced(self, coordinator) -> None:
        if self.store is not None:
            self.store.save_snapshot(coordinator.epoch, coordinator.total,
                                     coordinator.transitions, coordinator.reward_sums,
                                     coordinator.durable_log())
        if self._cut_at is not None:
            self.round_seconds.append(time.perf_counter() - self._cut_at)
            self._cut_at = None
        self.live.synced(self.round_seconds)

    # -- the app ---------------------------------------------------------------------------
    def app(self) -> web.Application:
        self._setup_checks()
        limits = {"max_line_size": api.MAX_LINE, "max_field_size": api.MAX_LINE}
        app = web.Application(client_max_size=MAX_BODY, handler_args=limits,
                              middlewares=[self._errors, self._authenticate, self._admit])
        app.add_routes([
            web.post("/v1/join", self.join),
            web.get("/v1/ws", self.websocket),
            web.get("/v1/events", self.events),
            web.post("/v1/progress", self.receive),
            web.post("/v1/sync", self.receive),
            web.post("/v1/counts", self.receive),
            web.post("/v1/report", self.receive),
            web.get("/v1/policy", self.policy),
            web.get("/v1/status", self.status),
            web.get("/v1/metrics", self.metrics),
            web.get("/v1/openapi.json", self.openapi),
        ])
        live.add_routes(app, self)
        app.on_shutdown.append(self._shutdown)
        if self.resume is not None or len(self.joined) == self.plan.agents:
            app.on_startup.append(self._resume_on_startup)
        return app

    def _setup_checks(self) -> None:
        """What every agent message is checked against: the events sent (recorded as the
        transport appends them), the agents' step bounds, the limits."""
        if getattr(self, "grants", None) is not None:
            return
        resumed = self.resume["epoch"] if self.resume is not None else -1
        end = self.resume.get("end") if self.resume is not None else None
        self.grants = Grants(self.plan.agents, self.transport.next_seq[0], resumed,
                             end["stops"] if end is not None else None)
        self.transport.on_event = self.grants.sent
        if self.resume is not None and self.resume.get("cut"):
            for agent, stop in self.resume["cut"].items():
                self.grants.cuts[agent][self.resume["epoch"]] = stop
        self.step_bounds = agent_bounds(self.plan)
        self.polls = AgentSlots(self.plan.agents, self.polls_per_agent, "long polls")
        self.socket_slots = AgentSlots(self.plan.agents, self.sockets_per_agent, "WebSockets")
        self.join_limit = RateLimit(burst=max(16, 2 * self.plan.agents),
                                    per_second=max(4.0, float(self.plan.agents)))
        quiet_bad_requests()

    async def _resume_on_startup(self, app: web.Application) -> None:
        self._start()  # a restarted coordinator goes on at once; agents rejoin

    @web.middleware
    async def _errors(self, request: web.Request, handler):
        try:
            return await handler(request)
        except api.Invalid as exc:
            return _error(exc.status, str(exc))
        except web.HTTPException as exc:
            if exc.status < 400:
                raise
            reason = exc.text if exc.text and not exc.text.startswith(str(exc.status)) \
                else exc.reason
            response = _error(exc.status, reason)
            for name in ("Allow", "Retry-After"):
                if name in exc.headers:
                    response.headers[name] = exc.headers[name]
            return response

    @web.middleware
    async def _admit(self, request: web.Request, handler):
        """Unknown query parameters are refused (422), join attempts rate-limited (429)."""
        unknown = set(request.query) - QUERY_PARAMETERS.get(request.path, set())
        if unknown:
            raise api.Invalid(422, f"unknown query parameter(s) {', '.join(sorted(unknown))} "
                                   f"for {request.path}: see /v1/openapi.json")
        if request.path == "/v1/join" and not self.join_limit.take():
            raise web.HTTPTooManyRequests(
                text="too many join attempts: retry in a second", headers={"Retry-After": "1"})
        return await handler(request)

    @web.middleware
    async def _authenticate(self, request: web.Request, handler):
        if request.path == "/v1/openapi.json" or request.path in live.PUBLIC:
            return await handler(request)
        header = request.headers.get("Authorization", "")
        if not header.startswith("Bearer "):
            return _error(401, "missing bearer token: send 'Authorization: Bearer TOKEN'")
        if not same_secret(header[7:], self.token):
            return _error(403, "wrong bearer token")
        return await handler(request)

    async def _shutdown(self, app: web.Application) -> None:
        await self.close()

    async def close(self) -> None:
        """Graceful shutdown: close every WebSocket (code 1001), stop the coordinator,
        close the state file. Call it before the runner's cleanup."""
        for ws in list(self.sockets):
            await ws.close(code=1001, message=b"coordinator shutting down")
        if self.task is not None and not self.task.done():
            self.task.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await self.task
        if self.store is not None:
            self.store.close()
            self.store = None

    # -- handlers --------------------------------------------------------------------------
    async def join(self, request: web.Request) -> web.Response:
        """A first join takes a free slot (or the one named); a join sending its key is a
        reconnection; a join naming a silent agent's id without its key takes it over."""
        body = _decode(await request.read(), api.JoinRequest)
        given = request.headers.get(AGENT_KEY)
        members = self.members
        resume, takeover = None, False
        if body.agent is None:
            agent = members.free_slot()
            key = members.admit(agent)
        else:
            agent = body.agent
            if not 0 <= agent < self.plan.agents:
                raise api.Invalid(422, f"agent must be in 0..{self.plan.agents - 1}, got "
                                       f"{agent}")
            self._refuse_lost(agent)
            if agent not in members.keys:
                key = members.admit(agent)
            elif given is not None and members.holds(agent, given):
                key = given  # the same process, reconnecting
            elif self._live(agent):
                raise api.Invalid(409, f"agent {agent} is held by a live process "
                                       f"({self._contact(agent)}); a replacement can take "
                                       f"the slot once it has been silent for "
                                       f"{self.hold_seconds:g} s")
            else:  # its process died: the new one goes on from the agent's last upload
                key, resume = members.take_over(agent)
                takeover = True
                resent = self.transport.replace(agent)
                control = self.transport.accounting.control_messages
                control["replay"] = control.get("replay", 0) + resent
        self.joined.add(agent)
        self._seen(agent)
        self.live.joined(agent, takeover)
        if len(self.joined) == self.plan.agents and self.task is None:
            self._start()
        return _json(api.JoinResponse(agent, self.plan, key, resume))

    def _live(self, agent: int) -> bool:
        """The slot's holder is connected, or was heard from within ``hold_seconds``."""
        seen = self.last_seen.get(agent)
        return (agent in self.connected or self.polls.used[agent] > 0
                or (seen is not None and time.time() - seen < self.hold_seconds))

    def _contact(self, agent: int) -> str:
        if agent in self.connected or self.polls.used[agent]:
            return "connected"
        return f"last contact {time.time() - self.last_seen.get(agent, 0.0):.1f} s ago"

    def _start(self) -> None:
        self.task = asyncio.get_running_loop().create_task(self._run())

    async def _run(self) -> None:
        try:
            log = await self.coordinator.run(self.resume)
            self.result = self.plan.result(log, self._accounting(),
                                           self.coordinator.server_triggers, engine="actors")
        except Exception as exc:  # reported by `serve`, never swallowed
            self.error = exc
        finally:
            self.done.set()

    def _accounting(self):
        """The run's accounting: the coordinator's sends plus the agents' posts."""
        accounting = Accounting(self.transport.accounting.protocol)
        accounting.messages, accounting.bytes, accounting.control_messages = self._totals()
        return accounting

    def _totals(self) -> tuple[Counter[str], Counter[str], Counter[str]]:
        """Messages, bytes and control messages by kind, the agents' posts included."""
        mine, theirs = self.transport.accounting, self.agent_accounting
        return (Counter(mine.messages) + Counter(theirs["messages"]),
                Counter(mine.bytes) + Counter(theirs["bytes"]),
                Counter(mine.control_messages) + Counter(theirs["control"]))

    async def websocket(self, request: web.Request) -> web.WebSocketResponse:
        agent, after = self._agent_query(request)
        ws = web.WebSocketResponse(heartbeat=20.0)
        if not ws.can_prepare(request).ok:
            raise api.Invalid(400, "not a WebSocket upgrade: connect with a WebSocket client")
        with self.socket_slots.hold(agent):
            await ws.prepare(request)
            return await self._serve_socket(ws, agent, after)

    async def _serve_socket(self, ws: web.WebSocketResponse, agent: int,
                            after: int) -> web.WebSocketResponse:
        sockets = self.sockets
        sockets.add(ws)
        self.connected.add(agent)
        try:
            while not ws.closed:
                events = self.transport.events_after(agent, after)
                for seq, data in events:
                    await ws.send_str(f'{{"seq":{seq},"message":{data.decode()}}}')
                    after = seq
                self._seen(agent)
                waiter = asyncio.ensure_future(self.transport.wait_for_events(agent, after, 30))
                reader = asyncio.ensure_future(ws.receive())
                done, _ = await asyncio.wait({waiter, reader},
                                             return_when=asyncio.FIRST_COMPLETED)
                if reader in done:
                    waiter.cancel()
                    frame = reader.result()
                    if frame.type in (WSMsgType.CLOSE, WSMsgType.CLOSED, WSMsgType.ERROR):
                        break
                else:
                    reader.cancel()
        except ConnectionResetError:  # the agent's end went away mid-send: it reconnects
            pass
        finally:
            self.connected.discard(agent)
            sockets.discard(ws)
        return ws

    async def events(self, request: web.Request) -> web.Response:
        agent, after = self._agent_query(request)
        try:
            timeout = float(request.query.get("timeout", min(25.0, self.max_poll)))
        except ValueError:
            raise api.Invalid(422, "timeout must be a number of seconds") from None
        if not 0 <= timeout <= self.max_poll:
            raise api.Invalid(422, f"timeout must be in [0, {self.max_poll:g}] seconds, got "
                                   f"{timeout}")
        with self.polls.hold(agent):
            await self.transport.wait_for_events(agent, after, timeout)
        self._seen(agent)
        events = [{"seq": seq, "message": json.loads(data)}
                  for seq, data in self.transport.events_after(agent, after)]
        return web.json_response({"events": events})

    async def receive(self, request: web.Request) -> web.Response:
        raw = await request.read()
        envelope = _decode(raw, Envelope)
        message = envelope.message
        endpoint = request.path.rsplit("/", 1)[-1]
        expected = {"progress": msg.Progress, "sync": msg.SyncRequest, "counts": msg.Counts,
                    "report": msg.Report}[endpoint]
        if not isinstance(message, expected):
            raise api.Invalid(422, f"/v1/{endpoint} takes a {expected.__name__} message, "
                                   f"not {type(message).__name__}")
        agent = envelope.agent
        if agent >= self.plan.agents:
            raise api.Invalid(422, f"agent must be in 0..{self.plan.agents - 1}, got {agent}")
        self.members.check_key(agent, request.headers.get(AGENT_KEY))
        self._refuse_lost(agent)
        if getattr(message, "agent", agent) != agent:
            raise api.Invalid(409, f"the envelope says agent {agent} but the message says "
                                   f"{message.agent}")
        context = api.Context(envelope.reply_to, self.grants, self.step_bounds,
                              self.coordinator.log)
        api.check_message(message, self.plan, self.coordinator.epoch, context)  # no change
        self._seen(agent)
        key = (agent, envelope.reply_to, message.KIND)
        if key in self.replies:
            return _json(api.Ack(True, duplicate=True))
        if getattr(message, "epoch", self.coordinator.epoch) < self.coordinator.epoch:
            # a late retry of an epoch that is over: received before, or moot
            return _json(api.Ack(True, duplicate=True))
        if type(message) is msg.Progress and self.grants.from_before(envelope.reply_to):
            # It answers an advance of the process before a restart (a POST the kill cut
            # off, retried, or an event read before the kill). This process sends its own
            # windows and the agent answers each; the coordinator takes an agent's next
            # progress as its answer to the window it awaits, so this one would make each
            # later answer one window late and could hide the agent's trigger from the
            # cut. It carries no sample: moot.
            self.replies.add(key)
            return _json(api.Ack(True, duplicate=True))
        if isinstance(message, msg.SyncRequest | msg.Report):
            once = (agent, getattr(message, "epoch", -1), message.KIND)
            if once in self.once:  # one request per (agent, epoch), one report per agent
                self.replies.add(key)
                return _json(api.Ack(True, duplicate=True))
            if isinstance(message, msg.Report) and self.store is not None:
                self.store.save_report(message)  # before its acknowledgement
            self.once.add(once)
        if isinstance(message, msg.Counts):
            upload = (agent, message.epoch)
            if upload in self.uploads or (
                    self.store is not None and self.store.has_upload(agent, message.epoch)):
                self.uploads.add(upload)  # one upload per (agent, epoch), whatever it answers
                self.replies.add(key)
                return _json(api.Ack(True, duplicate=True))
            position = self.members.position(message, envelope.state)
            if self.store is not None:
                self.store.save_upload(message, position)
            self.uploads.add(upload)
            self.members.positions[agent] = position
            self.transport.uploaded(agent)
        self.replies.add(key)
        self._count(message, len(raw) - _state_size(envelope.state))
        self.transport.inbox.put(message)
        self.live.received(agent, message)
        return _json(api.Ack(True))

    async def policy(self, request: web.Request) -> web.Response:
        c = self.coordinator
        if not c.log.policies:
            raise api.Invalid(409, "no policy yet: the run starts when every agent has joined")
        return _json(api.PolicyView(c.epoch, c.log.times[-1], c.log.policies[-1].tolist(),
                                    c.counts.visits.tolist()))

    async def status(self, request: web.Request) -> web.Response:
        c = self.coordinator
        state = "finished" if self.done.is_set() else "running" if self.task else "waiting"
        return _json(api.Status(state, self.plan.algorithm, self.plan.agents, len(self.joined),
                                c.epoch, len(c.log.times), self.plan.horizon, self.restarts))

    async def metrics(self, request: web.Request) -> web.Response:
        c = self.coordinator
        lost = {entry["agent"] for entry in c.log.lost}
        agents = [api.AgentStatus(i, i in self.joined,
                                  i in self.connected or self.polls.used[i] > 0,
                                  self.last_seen.get(i), i in lost, self.replacements[i])
                  for i in range(self.plan.agents)]
        messages, size, control = self._totals()
        return _json(api.Metrics(len(c.log.times), dict(messages), dict(size), dict(control),
                                 agents, api.RoundSeconds.of(self.round_seconds)))

    async def openapi(self, request: web.Request) -> web.Response:
        return web.json_response(api.openapi(self.plan, max_poll=self.max_poll))

    # -- helpers ---------------------------------------------------------------------------
    def _agent_query(self, request: web.Request) -> tuple[int, int]:
        try:
            agent = int(request.query["agent"])
            after = int(request.query.get("after", "0"))
        except (KeyError, ValueError):
            raise api.Invalid(422, "query needs agent=<id> and optionally after=<event "
                                   "number>, both integers") from None
        if not 0 <= agent < self.plan.agents or after < 0:
            raise api.Invalid(422, f"agent must be in 0..{self.plan.agents - 1} and after "
                                   ">= 0")
        self.members.check_key(agent, request.headers.get(AGENT_KEY))
        self._refuse_lost(agent)
        last = self.transport.last_seq(agent)
        if after > last:
            raise api.Invalid(409, f"after = {after} but the last event of agent {agent} is "
                                   f"{last}: pass the number of the last event you received")
        return agent, after

    def _refuse_lost(self, agent: int) -> None:
        if agent in self.lost_before or any(entry["agent"] == agent
                                            for entry in self.coordinator.log.lost):
            raise api.Invalid(409, f"agent {agent} was declared lost (silent for longer than "
                                   "the agent timeout); the fleet went on without it")

    def _seen(self, agent: int) -> None:
        self.last_seen[agent] = time.time()

    def _count(self, message: msg.Message, size: int) -> None:
        protocol = message.PROTOCOL and not self.plan.interleaved
        group = "messages" if protocol else "control"
        self.agent_accounting[group][message.KIND] = \
            self.agent_accounting[group].get(message.KIND, 0) + 1
        if protocol:
            self.agent_accounting["bytes"][message.KIND] = \
                self.agent_accounting["bytes"].get(message.KIND, 0) + size


def api_counters() -> dict[str, dict[str, int]]:
    return {"messages": {}, "bytes": {}, "control": {}}


def _state_size(state: msg.AgentState | None) -> int:
    """Bytes of an envelope's ``"state"`` member: the service's resumption data, which the
    accounting leaves out of the modelled algorithm's bytes."""
    return 0 if state is None else len(b',"state":') + len(msgspec.json.encode(state))


def _decode(raw: bytes, kind):
    """The request body as ``kind`` (JSON numbers like ``2.0`` count as integers, as in
    JSON Schema)."""
    try:
        return msgspec.json.decode(raw, type=kind)
    except msgspec.ValidationError as exc:
        try:
            return msgspec.convert(_integral(msgspec.json.decode(raw)), kind)
        except msgspec.ValidationError:
            raise api.Invalid(422, f"invalid request: {exc}") from None
        except msgspec.DecodeError as bad:
            raise api.Invalid(400, f"malformed JSON: {bad}") from None
    except msgspec.DecodeError as exc:
        raise api.Invalid(400, f"malformed JSON: {exc}") from None


def _integral(value):
    """``value`` with every float that is a whole number made an int."""
    if isinstance(value, float):
        return int(value) if value.is_integer() else value
    if isinstance(value, list):
        return [_integral(item) for item in value]
    if isinstance(value, dict):
        return {key: _integral(item) for key, item in value.items()}
    return value


def _json(payload, status: int = 200) -> web.Response:
    return web.Response(body=msgspec.json.encode(payload), status=status,
                        content_type="application/json")


def _error(status: int, message: str) -> web.Response:
    return _json(api.Error(message, status), status=status)
