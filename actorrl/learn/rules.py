"""When an epoch ends: the sync rules of dist-UCRL, UCRL2 / mod-UCRL2 and the periodic baseline.

Counts are integers, so the comparisons are exact.
"""

from __future__ import annotations

import numba as nb

DIST_UCRL = 0
"""Agent ``i`` requests a sync once ``nu_ik(s, a) >= max(1, N_k(s, a)) / M``."""
DOUBLING = 1
"""UCRL2 and mod-UCRL2: the epoch ends once ``nu_k(s, a) >= max(1, N_k(s, a))``."""
PERIODIC = 2
"""Baseline: a sync every ``period`` steps."""

ALGORITHM_RULES = {"dist-ucrl": DIST_UCRL, "ucrl2": DIST_UCRL, "mod-ucrl2": DOUBLING,
                   "periodic": PERIODIC}
"""Every algorithm's rule. With M = 1 dist-UCRL's rule is UCRL2's doubling rule."""


@nb.njit(cache=True, inline="always")
def dist_ucrl_triggers(agent_epoch_visits: int, epoch_start_visits: int, agents: int) -> bool:
    """dist-UCRL's per-agent trigger for the pair just visited."""
    return agent_epoch_visits * agents >= max(1, epoch_start_visits)


@nb.njit(cache=True, inline="always")
def doubling_triggers(epoch_visits: int, epoch_start_visits: int) -> bool:
    """UCRL2's doubling trigger for the pair just visited."""
    return epoch_visits >= max(1, epoch_start_visits)


@nb.njit(cache=True, inline="always")
def periodic_triggers(step: int, period: int) -> bool:
    """The periodic baseline's schedule."""
    return step % period == 0
