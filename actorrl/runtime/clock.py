"""Simulated time: the exact tick grid of constant speeds, and the clocks that pace it.

*Exact time.* A speed means the decimal its user wrote (``0.7`` is 7/10: the shortest
decimal of the float, ``Fraction(repr(v))``), so with constant durations agent ``i``'s
``n``-th step completes at exactly ``n / v_i``. :class:`TimeGrid` puts every such time,
the horizon, the latency and the other times a run is given on one integer grid of
``per_unit`` ticks per unit of simulated time (the least common multiple of the speeds'
numerators and of the other times' denominators). Inside the runtime times are counted
in ticks, held as integer-valued 64-bit floats: sums and comparisons of integers below
``2**53`` are exact, so the compiled kernels compare completion times exactly at no extra
cost. Times leave the runtime (results, messages on the wire) as floats ``k / per_unit``;
a receiver maps them back to their tick exactly (:meth:`TimeGrid.ticks`), which holds
for every time below :data:`MAX_TICKS` ticks. Random durations stay float64 sums: their
grid is the identity (``exact`` False).

*Clocks.* As in SimPy's ``Environment`` / ``RealtimeEnvironment``: the virtual clock
never sleeps (a run goes as fast as the CPU allows); the wall clock maps simulated time
to seconds and waits for it.
"""

from __future__ import annotations

import asyncio
import functools
import math
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

MAX_TICKS = 2**52
"""Every time of a run must stay below this many ticks (exact in a 64-bit float, and
recovered exactly from the float ``k / per_unit`` that carries it on the wire)."""


def decimal(value: float) -> Fraction:
    """The number a user means by ``value``: the shortest decimal of the float."""
    return Fraction(repr(float(value)))


class GridOverflow(ValueError):
    """The exact tick grid of a run's speeds and times does not fit in 64-bit times."""


@dataclass(frozen=True, slots=True)
class TimeGrid:
    """``per_unit`` ticks per unit of simulated time (``exact``), or float time."""

    per_unit: int = 1
    exact: bool = True

    @property
    def min_window(self) -> float:
        """The shortest stretch of simulated time worth asking agents to run: one tick."""
        return 1.0 if self.exact else 1e-9

    def ticks(self, t: float) -> float:
        """The tick of a time on the grid: a time the run was given, or one sent as
        ``k / per_unit`` (exact below :data:`MAX_TICKS`)."""
        if not self.exact:
            return t
        d = self.per_unit
        k = t * d
        if k.is_integer() and k / d == t:  # the usual case: the product is exact
            return k
        k = round(k)  # off by at most one tick: then k - 1 or k + 1
        for candidate in (k, k - 1, k + 1):
            if float(candidate) / d == t:
                return float(candidate)
        raise ValueError(f"time {t!r} is not on this run's grid of 1/{d} time units")

    def ticks_of(self, times) -> np.ndarray:
        """:meth:`ticks` of an array of times (vectorised)."""
        t = np.array(times, dtype=np.float64)
        if not self.exact:
            return t
        d = float(self.per_unit)
        k = np.rint(t * d)  # off by at most one tick: then k - 1 or k + 1
        k[(k / d) != t] -= 1.0
        k[(k / d) != t] += 2.0
        if ((k / d) != t).any():
            raise ValueError(f"times are not on this run's grid of 1/{self.per_unit} time units")
        return k

    def floor(self, t: float) -> float:
        """The last tick at or before any time ``t`` (a threshold: steps completed by
        ``t`` are those completed by this tick)."""
        if not self.exact:
            return float(t)
        return float(math.floor(Fraction(t) * self.per_unit))

    def time(self, ticks: float) -> float:
        """Simulated time of a tick, as a float (the nearest float to ``k / per_unit``)."""
        return ticks / self.per_unit if self.exact else ticks

    def times(self, ticks) -> np.ndarray:
        """:meth:`time` of an array of ticks."""
        t = np.array(ticks, dtype=np.float64)
        return t / self.per_unit if self.exact else t

    def exact_time(self, ticks: float) -> Fraction:
        """The exact simulated time of a tick."""
        if not self.exact:
            return Fraction(ticks)
        return Fraction(int(ticks), self.per_unit)

    def step(self, speed: float) -> float:
        """A constant step's duration ``1 / speed`` in ticks (0 for float time)."""
        return _step(self.per_unit, float(speed)) if self.exact else 0.0

    def before(self, ticks: float) -> float:
        """The latest time strictly before ``ticks`` that a step can complete at."""
        return ticks - 1.0 if self.exact else float(np.nextafter(ticks, -np.inf))

    @classmethod
    def build(cls, constant: bool, speeds: Sequence[float], horizon: float,
              times: Iterable[float] = ()) -> TimeGrid:
        """The grid of a run: exact for ``constant`` durations with ``speeds``, holding
        ``horizon`` and ``times`` (latency, ...); raises :class:`GridOverflow`."""
        return _build(bool(constant), tuple(float(v) for v in speeds), float(horizon),
                      tuple(float(t) for t in times))


@functools.lru_cache(maxsize=64)
def _build(constant: bool, speeds: tuple[float, ...], horizon: float,
           times: tuple[float, ...]) -> TimeGrid:
    if not constant:
        return TimeGrid(1, exact=False)
    d = math.lcm(*(decimal(v).numerator for v in speeds),
                 *(decimal(t).denominator for t in (horizon, *times)))
    largest = max((horizon, *times))
    if decimal(largest) * d >= MAX_TICKS:
        others = [t for t in times if t]
        also = f" (and times {others})" if others else ""
        raise GridOverflow(
            f"speeds {list(speeds)} with horizon {horizon}{also} have no exact time grid "
            f"in 64-bit times: steps of 1/v_i complete on a grid of 1/{_short(d)} time units "
            f"(the least common multiple of the speeds' numerators and of the times' "
            f"denominators), and {largest} is {_short(decimal(largest) * d)} ticks, more "
            f"than the 2**52 that are exact. Use speeds with fewer decimals or common "
            f"factors (e.g. 0.5, 1.5, 2.5), a shorter horizon, or random durations "
            f"(actorrl.durations.exponential / lognormal)"
        )
    return TimeGrid(d)


@functools.lru_cache(maxsize=1024)
def _step(per_unit: int, speed: float) -> float:
    ticks = per_unit / decimal(speed)
    assert ticks.denominator == 1, "the grid is built from the speeds' numerators"
    return float(ticks.numerator)


def _short(n) -> str:
    """A count as written, or in scientific notation when it is long."""
    return str(n) if n < 10**15 else f"{float(n):.3e}"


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
