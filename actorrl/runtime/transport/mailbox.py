"""A minimal single-consumer asyncio mailbox (lighter than ``asyncio.Queue``)."""

from __future__ import annotations

import asyncio
from collections import deque
from typing import Generic, TypeVar

T = TypeVar("T")


class Mailbox(Generic[T]):
    """FIFO delivery to exactly one awaiting consumer."""

    __slots__ = ("_items", "_loop", "_waiter")

    def __init__(self) -> None:
        self._items: deque[T] = deque()
        self._waiter: asyncio.Future[None] | None = None
        # the consumer's loop, looked up once (Python 3.11's lookup makes a system call)
        self._loop: asyncio.AbstractEventLoop | None = None

    def put(self, item: T) -> None:
        self._items.append(item)
        waiter = self._waiter
        if waiter is not None:
            self._waiter = None
            if not waiter.done():
                waiter.set_result(None)

    async def get(self) -> T:
        if not self._items:
            if self._waiter is not None:
                raise RuntimeError("a Mailbox has a single consumer")
            loop = self._loop
            if loop is None or loop.is_closed():
                loop = self._loop = asyncio.get_running_loop()
            waiter = self._waiter = loop.create_future()
            try:
                await waiter
            finally:  # cancelled (a timeout): the next get may wait again
                if self._waiter is waiter:
                    self._waiter = None
        return self._items.popleft()

    def poll(self) -> T | None:
        """The next item if one is there (it is taken), else None: never waits."""
        items = self._items
        return items.popleft() if items else None

    def __len__(self) -> int:
        return len(self._items)
