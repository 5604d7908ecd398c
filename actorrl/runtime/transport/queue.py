"""In-process transport over asyncio mailboxes (messages are passed as objects, counted
with the byte size of their wire encoding)."""

from __future__ import annotations

from collections.abc import Awaitable, Callable

from actorrl.runtime.messages import AnyMessage
from actorrl.runtime.transport.base import Transport
from actorrl.runtime.transport.mailbox import Mailbox


class QueueTransport(Transport):
    """One mailbox per agent and one for the coordinator."""

    def __init__(self, agents: int, protocol: bool = True) -> None:
        super().__init__(agents, protocol)
        self._coordinator: Mailbox[AnyMessage] = Mailbox()
        self._agents: list[Mailbox[AnyMessage]] = [Mailbox() for _ in range(agents)]

    async def to_coordinator(self, message: AnyMessage, size: int | None = None) -> None:
        self.post(message, size)

    def post(self, message: AnyMessage, size: int | None = None) -> None:
        """:meth:`to_coordinator` without a coroutine: a put never waits."""
        self.accounting.record(message, size)
        self._coordinator.put(message)

    def agent_poster(self) -> Callable[..., None]:
        return self.post

    async def to_agent(self, agent: int, message: AnyMessage) -> None:
        self.accounting.record(message)
        self._agents[agent].put(message)

    async def broadcast(self, agents: list[int], message: AnyMessage) -> None:
        self.accounting.record(message, copies=len(agents))
        for agent in agents:
            self._agents[agent].put(message)

    async def coordinator_inbox(self) -> AnyMessage:
        return await self._coordinator.get()

    async def agent_inbox(self, agent: int) -> AnyMessage:
        return await self._agents[agent].get()

    def coordinator_receiver(self) -> Callable[[], Awaitable[AnyMessage]]:
        return self._coordinator.get

    def coordinator_poller(self) -> Callable[[], AnyMessage | None]:
        return self._coordinator.poll

    def agent_receiver(self, agent: int) -> Callable[[], Awaitable[AnyMessage]]:
        return self._agents[agent].get
