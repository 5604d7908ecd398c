"""How many steps an agent can have completed by a simulated time: the bound every count
and step list an agent sends is checked against.

Step durations are a pure function of ``(seed, agent, n)``, so the completion time of an
agent's ``n``-th step is known without the agent. With constant durations it is exact on
the run's tick grid (step ``n`` completes at tick ``n * step``). With random durations
:class:`StepBound` walks them with the agents' own compiled duration code and the same
accumulation as their stepping kernel, so its answers are exact; it keeps a mark every
:data:`MARK_EVERY` steps, so a query walks at most that many steps (compiled: no Python
per step).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from actorrl.kernels.step import CONSTANT, step_duration
from actorrl.runtime.clock import TimeGrid

MARK_EVERY = 1024


@nb.njit(cache=True)
def _walk(kind: int, speed: float, sigma: float, seed: int, agent: int, n: int, t: float,
          limit: float, strict: bool, max_steps: int) -> tuple[int, float]:
    """From ``t`` after ``n`` steps, take at most ``max_steps`` steps completing by
    ``limit`` (strictly before it when ``strict``); returns the new ``(n, t)``."""
    for _ in range(max_steps):
        completion = t + step_duration(kind, speed, sigma, seed, agent, n + 1)
        if completion > limit or (strict and completion == limit):
            break
        n += 1
        t = completion
    return n, t


@nb.njit(cache=True)
def _times(kind: int, speed: float, sigma: float, seed: int, agent: int, n: int, t: float,
           count: int) -> np.ndarray:
    """Completion times of the ``count`` steps after step ``n`` (completed at ``t``)."""
    out = np.empty(count)
    for k in range(count):
        t = t + step_duration(kind, speed, sigma, seed, agent, n + k + 1)
        out[k] = t
    return out


class StepBound:
    """Agent ``agent``'s step-completion times, for exact counts of steps by a time."""

    def __init__(self, kind: int, speed: float, sigma: float, seed: int, agent: int,
                 horizon: float, grid: TimeGrid | None = None) -> None:
        self.args = (kind, float(speed), float(sigma), seed, agent)
        self.horizon = horizon
        self.marks = [0.0]  # marks[j]: completion time of step j * MARK_EVERY
        grid = grid or TimeGrid.build(kind == CONSTANT, [speed], horizon)
        self.grid = grid
        self.step = grid.step(speed) if kind == CONSTANT and grid.exact else 0.0

    def steps_by(self, time: float, strict: bool = False) -> int:
        """Steps completed by ``time`` (before it if ``strict``); times past the horizon
        count as the horizon."""
        limit = min(time, self.horizon)
        if limit < 0 or (strict and limit <= 0):
            return 0
        if self.step:  # exact: the limit's tick (a time sent as k / D), or the one before
            try:
                ticks = self.grid.ticks(limit) - (1.0 if strict else 0.0)
            except ValueError:  # not a time of the grid: steps completed before it
                ticks = self.grid.floor(limit)
            return int(ticks // self.step)
        marks = self.marks
        while marks[-1] <= limit:
            n, t = _walk(*self.args, (len(marks) - 1) * MARK_EVERY, marks[-1], np.inf, False,
                         MARK_EVERY)
            marks.append(t)
        j = int(np.searchsorted(marks, limit, side="left" if strict else "right")) - 1
        n, _ = _walk(*self.args, j * MARK_EVERY, marks[j], limit, strict, MARK_EVERY)
        return n

    def times(self, first: int, last: int) -> np.ndarray:
        """Completion times of steps ``first..last`` (1-based; step 0 is the start, at 0)."""
        if first < 1 or last < first:
            return np.empty(0)
        if self.step:
            return self.grid.times(np.arange(first, last + 1) * self.step)
        self.steps_by(self.horizon)  # marks up to the horizon
        j = min((first - 1) // MARK_EVERY, len(self.marks) - 1)
        n, t = _walk(*self.args, j * MARK_EVERY, self.marks[j], np.inf, False,
                     first - 1 - j * MARK_EVERY)
        return _times(*self.args, n, t, last - first + 1)

    def time_of(self, n: int) -> float:
        """Completion time of step ``n`` (0 for step 0)."""
        return float(self.times(n, n)[0]) if n >= 1 else 0.0


def agent_bounds(plan) -> list[StepBound]:
    """One :class:`StepBound` per agent of a run plan."""
    return [StepBound(plan.duration_kind, plan.speeds[i], plan.sigma, plan.seed, i,
                      plan.horizon, plan.grid) for i in range(plan.agents)]
