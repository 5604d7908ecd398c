"""Clocks: simulated time for in-process runs, wall-clock time for real remote agents.

As in SimPy's ``Environment`` / ``RealtimeEnvironment``: the virtual clock never sleeps
(a run goes as fast as the CPU allows); the wall clock maps simulated time to seconds
and waits for it.
"""

from __future__ import annotations

import asyncio
import time


class VirtualClock:
    """Simulated time only: ``wait_until`` returns at once."""

    realtime = False

    def __init__(self) -> None:
        self.now = 0.0

    async def wait_until(self, t: float) -> None:
        self.now = max(self.now, t)


class WallClock:
    """Simulated time ``t`` happens ``t * seconds_per_unit`` seconds after ``start``."""

    realtime = True

    def __init__(self, seconds_per_unit: float, start: float | None = None) -> None:
        if not seconds_per_unit > 0:
            raise ValueError(f"seconds_per_unit must be > 0, got {seconds_per_unit!r}")
        self.seconds_per_unit = seconds_per_unit
        self.start = time.monotonic() if start is None else start

    @property
    def now(self) -> float:
        return (time.monotonic() - self.start) / self.seconds_per_unit

    async def wait_until(self, t: float) -> None:
        delay = self.start + t * self.seconds_per_unit - time.monotonic()
        if delay > 0:
            await asyncio.sleep(delay)
