"""Seeded random communicating MDPs in the Garnet style (Archibald et al. 1995)."""

from __future__ import annotations

import numpy as np

from actorrl.envs.mdp import TabularMDP
from actorrl.solve import is_communicating


def _positive_int(value: int, what: str, low: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
        raise ValueError(f"{what} = {value!r} must be an integer >= {low}")
    return int(value)


def garnet(
    n_states: int,
    n_actions: int,
    branching: int,
    seed: int,
    *,
    max_attempts: int = 1000,
    deterministic_rewards: bool = False,
    name: str | None = None,
) -> TabularMDP:
    """A random communicating MDP, a pure function of its arguments.

    Each pair ``(s, a)`` gets ``branching`` distinct successors drawn uniformly, with
    probabilities from a flat Dirichlet (the gaps between sorted uniforms), and a mean
    reward uniform in [0, 1]; the start law is uniform. Draws that are not communicating
    are rejected and redrawn from the same stream; after ``max_attempts`` rejections a
    ValueError says how to make communicating draws likelier.
    """
    n = _positive_int(n_states, "n_states")
    m = _positive_int(n_actions, "n_actions")
    b = _positive_int(branching, "branching")
    if b > n:
        raise ValueError(f"branching = {b} cannot exceed n_states = {n}")
    attempts = _positive_int(max_attempts, "max_attempts")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(f"seed = {seed!r} must be a non-negative integer")
    rng = np.random.default_rng(int(seed))
    for _ in range(attempts):
        successors = np.argsort(rng.random((n, m, n)), axis=2)[:, :, :b]
        weights = rng.dirichlet(np.ones(b), size=(n, m))
        p = np.zeros((n, m, n))
        np.put_along_axis(p, successors, weights, axis=2)
        p /= p.sum(axis=2, keepdims=True)
        r = rng.random((n, m))
        mdp = TabularMDP(
            p,
            r,
            None,
            deterministic_rewards=deterministic_rewards,
            name=name if name is not None else f"garnet({n},{m},{b},seed={int(seed)})",
        )
        if is_communicating(mdp):
            return mdp
    raise ValueError(
        f"no communicating Garnet MDP with n_states={n}, n_actions={m}, branching={b} in "
        f"{attempts} attempts (seed {int(seed)}): increase branching or n_actions, or "
        "max_attempts"
    )
