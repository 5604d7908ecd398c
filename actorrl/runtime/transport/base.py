"""The transport interface and its message accounting.

Agents and the coordinator only ever call these coroutines, so a transport (asyncio
queues in one process, HTTP between processes) plugs in without touching their logic.
Every message sent is counted by kind with the byte size of its wire encoding.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections import Counter
from collections.abc import Awaitable, Callable
from functools import partial

from actorrl.runtime.messages import (
    AnyMessage,
    Counts,
    Message,
    encoded_counts_size,
    encoded_size,
)


class Accounting:
    """Messages and bytes by kind, protocol and control apart.

    With ``protocol=False`` (mod-UCRL2, whose modelled protocol is one exchange per
    agent-step that the runtime carries in batches) every message sent is control, and
    the coordinator adds the modelled exchanges with :meth:`add_modelled`.

    The size of an uploaded :class:`~actorrl.runtime.messages.Counts` is counted later,
    for many at once (:func:`~actorrl.runtime.messages.encoded_counts_size`: the same
    figure, without encoding each); :attr:`bytes` includes them whenever it is read.
    """

    PENDING = 1024
    """How many uploads wait at most before their sizes are counted."""

    def __init__(self, protocol: bool = True) -> None:
        self.protocol = protocol
        self.messages: Counter[str] = Counter()
        self._bytes: Counter[str] = Counter()
        self.control_messages: Counter[str] = Counter()
        self.control_bytes: Counter[str] = Counter()
        self._last: Message | None = None
        self._last_size = 0
        self._uploads: list[Counts] = []  # sent, not sized yet (each sent once)

    @property
    def bytes(self) -> Counter[str]:
        """Bytes of protocol messages by kind."""
        self._size_uploads()
        return self._bytes

    @bytes.setter
    def bytes(self, totals: Counter[str]) -> None:
        self._uploads.clear()
        self._bytes = totals

    def add_modelled(self, kind: str, count: int) -> None:
        """Count ``count`` modelled protocol messages that travel inside batches."""
        self.messages[kind] += count

    def _size_uploads(self) -> None:
        if self._uploads:
            self._bytes[Counts.KIND] += encoded_counts_size(self._uploads)
            self._uploads.clear()

    def record(self, message: Message, size: int | None = None, copies: int = 1) -> None:
        """Count one message, with its size for protocol messages.

        ``size`` defaults to the length of the message's encoding (a broadcast object is
        encoded once); control messages are only counted unless a size is given.
        """
        kind = message.KIND
        if not (message.PROTOCOL and self.protocol):
            self.control_messages[kind] += copies
            if size is not None:
                self.control_bytes[kind] += size * copies
            return
        if size is None:
            if type(message) is Counts and copies == 1:
                self.messages[Counts.KIND] += 1
                if Counts.KIND not in self._bytes:  # the kinds keep their order of sending
                    self._bytes[Counts.KIND] = 0
                self._uploads.append(message)
                if len(self._uploads) >= self.PENDING:
                    self._size_uploads()
                return
            if message is not self._last:
                self._last, self._last_size = message, encoded_size(message)
            size = self._last_size
        self.messages[kind] += copies
        self._bytes[kind] += size * copies


class Transport(ABC):
    """Point-to-point delivery between the coordinator and ``agents`` agents."""

    def __init__(self, agents: int, protocol: bool = True) -> None:
        self.agents = agents
        self.accounting = Accounting(protocol)

    @abstractmethod
    async def to_coordinator(self, message: AnyMessage, size: int | None = None) -> None:
        """Send ``message`` from an agent to the coordinator; ``size``, when the sender
        knows it, is the length of its encoding (a transport that encodes the message
        counts what it sends instead)."""

    @abstractmethod
    async def to_agent(self, agent: int, message: AnyMessage) -> None:
        """Send ``message`` from the coordinator to ``agent``."""

    async def broadcast(self, agents: list[int], message: AnyMessage) -> None:
        """Send the same ``message`` to each of ``agents`` (one message per agent)."""
        for agent in agents:
            await self.to_agent(agent, message)

    @abstractmethod
    async def coordinator_inbox(self) -> AnyMessage:
        """The next message for the coordinator."""

    @abstractmethod
    async def agent_inbox(self, agent: int) -> AnyMessage:
        """The next message for ``agent``."""

    def coordinator_receiver(self) -> Callable[[], Awaitable[AnyMessage]]:
        """A callable awaiting the coordinator's next message (:meth:`coordinator_inbox`;
        a transport may hand out something faster)."""
        return self.coordinator_inbox

    def coordinator_poller(self) -> Callable[[], AnyMessage | None]:
        """A callable returning the coordinator's next message if it was delivered
        already, else None, without waiting (a transport that cannot tell always says
        None: the coordinator then awaits :meth:`coordinator_receiver`)."""
        return _nothing_yet

    def agent_poster(self) -> Callable[..., None] | None:
        """A plain callable doing what :meth:`to_coordinator` does, for a transport whose
        sends never wait (None: sends must be awaited)."""
        return None

    def agent_receiver(self, agent: int) -> Callable[[], Awaitable[AnyMessage]]:
        """A callable awaiting ``agent``'s next message (:meth:`agent_inbox` bound to it;
        a transport may hand out something faster)."""
        return partial(self.agent_inbox, agent)


def _nothing_yet() -> None:
    return None
