"""The HTTP transport: the same messages as in-process, carried by aiohttp.

Coordinator → agent messages are *events*: each agent has a numbered event log that the
server pushes over a WebSocket (``/v1/ws``) or hands out by long polling
(``/v1/events``); a reconnecting agent asks for the events after the last it saw.
Agent → coordinator messages are POSTed (``/v1/progress``, ``/v1/sync``,
``/v1/counts``, ``/v1/report``) with the number of the event they answer, which makes
retries idempotent. Byte counts are the sizes of the JSON bodies on the wire.
"""

from __future__ import annotations

import asyncio
import contextlib
import random
from collections.abc import Awaitable, Callable

import aiohttp
import msgspec

from actorrl.runtime import messages as msg
from actorrl.runtime.transport.base import Transport
from actorrl.runtime.transport.mailbox import Mailbox

ENDPOINTS = {msg.Progress: "progress", msg.SyncRequest: "sync", msg.Counts: "counts",
             msg.Report: "report"}


class Envelope(msgspec.Struct, frozen=True, forbid_unknown_fields=True, omit_defaults=True):
    """An agent's message and the event it answers; an upload (:class:`Counts`) carries
    the agent's position after it (``state``), from which a replacement process goes on."""

    agent: msg.Index
    reply_to: msg.Index
    message: msg.AnyMessage
    state: msg.AgentState | None = None


class Event(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """Event ``seq`` of an agent's log."""

    seq: msg.Index
    message: msg.AnyMessage


class HttpServerTransport(Transport):
    """Coordinator side: per-agent event logs, and an inbox fed by the request handlers."""

    def __init__(self, agents: int, protocol: bool = True) -> None:
        super().__init__(agents, protocol)
        self.inbox: Mailbox[msg.AnyMessage] = Mailbox()
        self.logs: list[list[tuple[int, bytes]]] = [[] for _ in range(agents)]
        self.next_seq = [1] * agents
        self.changed = [asyncio.Event() for _ in range(agents)]
        # per agent, the events sent since its last upload that a replacement needs
        self.replay: list[list[msg.AnyMessage]] = [[] for _ in range(agents)]
        # called with (agent, seq, message) for every event appended
        self.on_event: Callable[[int, int, msg.AnyMessage], None] | None = None

    async def to_agent(self, agent: int, message: msg.AnyMessage) -> None:
        self._append(agent, message, msg.encode(message))

    async def broadcast(self, agents: list[int], message: msg.AnyMessage) -> None:
        data = msg.encode(message)
        for agent in agents:
            self._append(agent, message, data)

    def coordinator_inbox(self) -> Awaitable[msg.AnyMessage]:  # type: ignore[override]
        return self.inbox.get()

    async def agent_inbox(self, agent: int) -> msg.AnyMessage:
        raise NotImplementedError("agents read their events over HTTP")

    async def to_coordinator(self, message: msg.AnyMessage, size: int | None = None) -> None:
        raise NotImplementedError("agents POST their messages over HTTP")

    def _append(self, agent: int, message: msg.AnyMessage, data: bytes) -> None:
        seq = self._log(agent, data)
        self.accounting.record(message, len(data))
        self._remember(agent, message)
        if self.on_event is not None:
            self.on_event(agent, seq, message)

    def _log(self, agent: int, data: bytes) -> int:
        seq = self.next_seq[agent]
        self.next_seq[agent] += 1
        self.logs[agent].append((seq, data))
        self.changed[agent].set()
        return seq

    def _remember(self, agent: int, message: msg.AnyMessage) -> None:
        """Keep what a replacement of ``agent`` needs: the epoch's policy, the latest
        window (it re-runs the steps up to it at once) and what came after it."""
        replay = self.replay[agent]
        kind = type(message)
        if kind is msg.Policy:
            replay.clear()
        elif kind is msg.Advance:
            replay[:] = [m for m in replay if type(m) is msg.Policy]
        replay.append(message)

    def uploaded(self, agent: int) -> None:
        """The agent's upload arrived: it needs none of the events before it again."""
        self.replay[agent].clear()

    def replace(self, agent: int) -> int:
        """Start the agent's event log afresh for a replacement process: the events since
        its last upload, numbered anew. Returns how many were re-sent."""
        self.logs[agent] = []
        replay = self.replay[agent]
        ends = [m for m in replay if type(m) is msg.Pause or type(m) is msg.Finish]
        if ends and not any(type(m) is msg.Advance for m in replay):
            # the window was sent before a restart: run up to the cut at once
            first = ends[0]
            epoch = first.epoch if type(first) is msg.Pause else replay_epoch(replay)
            window = msg.Advance(epoch, max(m.until for m in ends))
            position = next(i for i, m in enumerate(replay) if m in ends)
            replay.insert(position, window)
        for message in replay:
            seq = self._log(agent, msg.encode(message))
            if self.on_event is not None:
                self.on_event(agent, seq, message)
        return len(replay)

    def last_seq(self, agent: int) -> int:
        """The number of the last event given to the agent's log (0: none yet)."""
        return self.next_seq[agent] - 1

    def events_after(self, agent: int, after: int) -> list[tuple[int, bytes]]:
        """The agent's events numbered above ``after`` (older ones are dropped: seen).

        An ``after`` beyond the last event drops nothing that was not handed out."""
        after = min(after, self.last_seq(agent))
        log = self.logs[agent]
        while log and log[0][0] <= after:
            log.pop(0)
        return list(log)

    async def wait_for_events(self, agent: int, after: int, timeout: float) -> None:
        if self.events_after(agent, after):
            return
        self.changed[agent].clear()
        with contextlib.suppress(TimeoutError):
            await asyncio.wait_for(self.changed[agent].wait(), timeout)


def replay_epoch(replay: list[msg.AnyMessage]) -> int:
    """The epoch of a replay list (its policy's)."""
    return next((m.epoch for m in replay if type(m) is msg.Policy), 0)


class CoordinatorGone(RuntimeError):
    """The coordinator stayed unreachable through every retry."""


class HttpAgentTransport(Transport):
    """Agent side: POSTs with bounded retries and exponential backoff; events from a
    WebSocket that is re-opened (after re-joining) when it drops."""

    def __init__(self, session: aiohttp.ClientSession, url: str, token: str, agent: int,
                 retries: int = 8, backoff: float = 0.05, on_reconnect=None) -> None:
        super().__init__(1)
        self.session = session
        self.url = url.rstrip("/")
        self.headers = {"Authorization": f"Bearer {token}"}
        self.agent = agent
        self.retries = retries
        self.backoff = backoff
        self.on_reconnect = on_reconnect
        # the agent's position, sent with each upload
        self.checkpoint: Callable[[], msg.AgentState] | None = None
        self.last_seq = 0
        self.socket: aiohttp.ClientWebSocketResponse | None = None
        self.pending: list[tuple[int, msg.AnyMessage]] = []

    def identify(self, agent: int, key: str) -> None:
        """The slot and key the join gave: every later request sends them."""
        self.agent = agent
        self.headers["X-Agent-Key"] = key

    async def to_coordinator(self, message: msg.AnyMessage, size: int | None = None) -> None:
        state = self.checkpoint() if type(message) is msg.Counts and self.checkpoint else None
        body = msgspec.json.encode(Envelope(self.agent, self.last_seq, message, state),
                                   enc_hook=msg.encode_hook)
        self.accounting.record(message, len(body))
        await self.request("POST", f"/v1/{ENDPOINTS[type(message)]}", data=body)

    async def agent_inbox(self, agent: int) -> msg.AnyMessage:
        while True:
            if self.pending:
                seq, message = self.pending.pop(0)
                if seq > self.last_seq:
                    self.last_seq = seq
                    return message
                continue
            await self._receive()

    async def _receive(self) -> None:
        for attempt in range(self.retries + 1):
            try:
                if self.socket is None or self.socket.closed:
                    self.socket = await self.session.ws_connect(
                        f"{self.url}/v1/ws?agent={self.agent}&after={self.last_seq}",
                        headers=self.headers, heartbeat=20.0)
                frame = await self.socket.receive()
                if frame.type == aiohttp.WSMsgType.TEXT:
                    event = msgspec.json.decode(frame.data, type=Event)
                    self.pending.append((event.seq, event.message))
                    return
                self.socket = None  # closed or error: reconnect
            except (aiohttp.ClientError, OSError):
                self.socket = None
            if attempt:
                await asyncio.sleep(self._delay(attempt))
            if self.on_reconnect is not None:
                await self.on_reconnect()
        raise CoordinatorGone(f"the coordinator at {self.url} is gone: no events after "
                              f"{self.retries} retries")

    async def request(self, method: str, path: str, **kwargs) -> dict:
        """One API call with bounded retries (connection errors, 5xx and 429 only)."""
        headers = {**self.headers, "Content-Type": "application/json"}
        for attempt in range(self.retries + 1):
            try:
                async with self.session.request(method, self.url + path, headers=headers,
                                                **kwargs) as response:
                    if response.status < 500 and response.status != 429:
                        payload = await response.json()
                        if response.status >= 400:
                            raise ApiError(response.status, payload)
                        return payload
            except (TimeoutError, aiohttp.ClientConnectionError, OSError):
                pass
            await asyncio.sleep(self._delay(attempt))
        raise CoordinatorGone(f"the coordinator at {self.url} is gone: {method} {path} "
                              f"failed {self.retries + 1} times")

    def _delay(self, attempt: int) -> float:
        return min(2.0, self.backoff * 2**attempt) * (0.5 + random.random())

    async def to_agent(self, agent: int, message: msg.AnyMessage) -> None:
        raise NotImplementedError("the coordinator's events come from the server")

    async def coordinator_inbox(self) -> msg.AnyMessage:
        raise NotImplementedError("the coordinator reads its inbox on the server")

    async def close(self) -> None:
        if self.socket is not None:
            await self.socket.close()


class ApiError(RuntimeError):
    """The coordinator rejected a request (4xx) with a JSON error."""

    def __init__(self, status: int, payload: dict) -> None:
        self.status = status
        self.payload = payload
        super().__init__(f"HTTP {status}: {payload.get('error', payload)}")
