"""The transport interface and its message accounting.

Agents and the coordinator only ever call these four coroutines, so a transport (asyncio
queues in one process, HTTP between processes) plugs in without touching their logic.
Every message sent is counted by kind with the byte size of its wire encoding.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections import Counter

from actorrl.runtime.messages import Message, encode


class Accounting:
    """Messages and bytes by kind, protocol and control apart."""

    def __init__(self) -> None:
        self.messages: Counter[str] = Counter()
        self.bytes: Counter[str] = Counter()
        self.control_messages: Counter[str] = Counter()
        self.control_bytes: Counter[str] = Counter()

    def record(self, message: Message, size: int | None = None) -> None:
        """Count one message; ``size`` defaults to the length of its encoding."""
        if size is None:
            size = len(encode(message))
        if message.PROTOCOL:
            self.messages[message.KIND] += 1
            self.bytes[message.KIND] += size
        else:
            self.control_messages[message.KIND] += 1
            self.control_bytes[message.KIND] += size


class Transport(ABC):
    """Point-to-point delivery between the coordinator and ``agents`` agents."""

    def __init__(self, agents: int) -> None:
        self.agents = agents
        self.accounting = Accounting()

    @abstractmethod
    async def to_coordinator(self, message: Message) -> None:
        """Send ``message`` from an agent to the coordinator."""

    @abstractmethod
    async def to_agent(self, agent: int, message: Message) -> None:
        """Send ``message`` from the coordinator to ``agent``."""

    @abstractmethod
    async def coordinator_inbox(self) -> Message:
        """The next message for the coordinator."""

    @abstractmethod
    async def agent_inbox(self, agent: int) -> Message:
        """The next message for ``agent``."""
