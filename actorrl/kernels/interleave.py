"""mod-UCRL2's server-side trigger over the interleaved agent-steps of a window."""

from __future__ import annotations

import numba as nb
import numpy as np

from actorrl.learn.rules import doubling_triggers


@nb.njit(cache=True)
def first_doubling_trigger(
    pairs: np.ndarray,
    order: np.ndarray,
    epoch_visits: np.ndarray,
    epoch_start: np.ndarray,
    last_is_final: bool,
) -> int:
    """Walk the events ``order`` (already sorted by (time, agent)) adding their pairs to
    ``epoch_visits``; return the position in ``order`` of the first triggering event, or
    -1. The run's final event (when ``last_is_final``) starts no epoch.
    """
    n = order.shape[0]
    for k in range(n):
        e = order[k]
        s = pairs[e, 0]
        a = pairs[e, 1]
        epoch_visits[s, a] += 1
        if doubling_triggers(epoch_visits[s, a], epoch_start[s, a]) and not (
            last_is_final and k == n - 1
        ):
            return k
    return -1
