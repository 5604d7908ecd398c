"""How far agents run ahead of the cut: the coordinator's windows, and the early-stop hint
that agents in one process share.

The coordinator does not know an epoch's cut before some agent has triggered, so it lets
the agents run tentatively in windows of simulated time (:class:`Windows`): the first one
a multiple of the previous epoch's length, each further one a multiple of the last. Steps
past the cut are undone, so a long window wastes steps and a short one costs another
exchange with every agent.

Agents of one process step one after the other, and a trigger that one of them finds
bounds the cut for all of them: the cut of an epoch is at most any trigger of that epoch
plus the latency. :class:`StopHint` holds the least such bound found so far, and an agent
runs no further than it. That changes how far agents run ahead, never which steps they
keep, so agents sharing a hint can be given long windows at little cost.
"""

from __future__ import annotations

import math
from typing import NamedTuple


class Windows(NamedTuple):
    """The run-ahead windows of a dist-UCRL epoch: the first is ``first`` times the last
    epoch's length, each further one ``growth`` times the window before it (integers
    keep exact times on the tick grid)."""

    first: float
    growth: float


WINDOWS = Windows(2.0, 2.0)
"""For agents that run every window to its end (processes of their own, over HTTP)."""

HINTED_WINDOWS = Windows(8.0, 4.0)
"""For agents that share a :class:`StopHint`: a trigger found early cuts the others'
run-ahead short, so long windows save exchanges without wasting many steps."""


class StopHint:
    """The least stop of the current epoch known so far to the agents of one process
    (``trigger + latency``, in ticks): no agent keeps a step completed after it."""

    __slots__ = ("epoch", "latency", "stop")

    def __init__(self, latency: float = 0.0) -> None:
        self.latency = latency  # in ticks
        self.epoch = -1
        self.stop = math.inf

    def get(self, epoch: int) -> float:
        """The bound for epoch ``epoch`` (infinite while no trigger of it is known)."""
        return self.stop if epoch == self.epoch else math.inf

    def offer(self, epoch: int, trigger: float) -> None:
        """An agent's trigger (in ticks) in epoch ``epoch``."""
        stop = trigger + self.latency
        if epoch > self.epoch:
            self.epoch, self.stop = epoch, stop
        elif epoch == self.epoch and stop < self.stop:
            self.stop = stop
