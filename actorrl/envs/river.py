"""RiverSwim (Strehl & Littman 2008) with the parameters of Osband et al. (2013)."""

from __future__ import annotations

import numpy as np

from actorrl.envs.mdp import SUM_TOLERANCE, TabularMDP


def _probability(value: float, what: str) -> float:
    if not 0.0 <= value <= 1.0:
        raise ValueError(f"{what} = {value!r} must be a probability in [0, 1]")
    return float(value)


def riverswim(
    n_states: int = 6,
    *,
    p_right: float = 0.35,
    p_stay: float = 0.6,
    p_left: float = 0.05,
    p_right_start: float = 0.6,
    p_stay_end: float = 0.6,
    r_left: float = 0.005,
    r_right: float = 1.0,
    deterministic_rewards: bool = False,
    name: str | None = None,
) -> TabularMDP:
    """A chain of ``n_states`` states; state 0 is the left end, where the agent starts.

    Action 0, "left", always moves one state left (stays at the left end). Action 1,
    "right", in a middle state moves right w.p. ``p_right``, stays w.p. ``p_stay`` and
    slips left w.p. ``p_left``; at the left end it moves right w.p. ``p_right_start`` and
    stays otherwise; at the right end it stays w.p. ``p_stay_end`` and slips left
    otherwise. "left" at the left end earns ``r_left`` and "right" at the right end
    ``r_right`` (mean rewards, in [0, 1]); all others earn 0.
    """
    if isinstance(n_states, bool) or not isinstance(n_states, int | np.integer) or n_states < 2:
        raise ValueError(f"n_states = {n_states!r} must be an integer >= 2")
    for value, what in ((p_right, "p_right"), (p_stay, "p_stay"), (p_left, "p_left")):
        _probability(value, what)
    if abs(p_right + p_stay + p_left - 1.0) > SUM_TOLERANCE:
        raise ValueError(
            f"p_right + p_stay + p_left = {p_right + p_stay + p_left:.12g} must equal 1"
        )
    _probability(p_right_start, "p_right_start")
    _probability(p_stay_end, "p_stay_end")
    for value, what in ((r_left, "r_left"), (r_right, "r_right")):
        if not 0.0 <= value <= 1.0:
            raise ValueError(f"{what} = {value!r} must be a mean reward in [0, 1]")
    n = int(n_states)
    left, right = 0, 1
    p = np.zeros((n, 2, n))
    states = np.arange(n)
    p[states, left, np.maximum(states - 1, 0)] = 1.0
    middle = states[1:-1]
    p[middle, right, middle + 1] = p_right
    p[middle, right, middle] = p_stay
    p[middle, right, middle - 1] = p_left
    p[0, right, 1] = p_right_start
    p[0, right, 0] = 1.0 - p_right_start
    p[n - 1, right, n - 1] = p_stay_end
    p[n - 1, right, n - 2] = 1.0 - p_stay_end
    r = np.zeros((n, 2))
    r[0, left] = r_left
    r[n - 1, right] = r_right
    initial = np.zeros(n)
    initial[0] = 1.0
    return TabularMDP(
        p,
        r,
        initial,
        deterministic_rewards=deterministic_rewards,
        name=name if name is not None else f"riverswim{n}",
        state_names=tuple(str(s) for s in range(n)),
        action_names=("left", "right"),
    )
