"""``check_mdp``: a ``check_env``-style validator for user-supplied MDPs."""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Mapping
from typing import Any

import numpy as np

from actorrl.envs.mdp import TabularMDP
from actorrl.envs.toytext import from_gymnasium
from actorrl.solve import require_communicating

_OPTIONAL = ("initial", "deterministic_rewards", "name", "state_names", "action_names")


class MDPWarning(UserWarning):
    """A valid MDP that is probably not what was meant."""


def _to_mdp(mdp_like: Any) -> TabularMDP:
    if isinstance(mdp_like, TabularMDP):
        return dataclasses.replace(mdp_like)  # re-runs every check
    if isinstance(mdp_like, Mapping):
        if "transitions" not in mdp_like or "rewards" not in mdp_like:
            raise ValueError("a mapping must have 'transitions' and 'rewards' keys")
        return TabularMDP(**dict(mdp_like))
    if isinstance(mdp_like, tuple | list) and len(mdp_like) in (2, 3):
        return TabularMDP(*mdp_like)
    if hasattr(mdp_like, "transitions") and hasattr(mdp_like, "rewards"):
        extra = {k: getattr(mdp_like, k) for k in _OPTIONAL if hasattr(mdp_like, k)}
        return TabularMDP(mdp_like.transitions, mdp_like.rewards, **extra)
    if hasattr(getattr(mdp_like, "unwrapped", mdp_like), "P"):
        return from_gymnasium(mdp_like)
    raise ValueError(
        f"cannot read an MDP from {type(mdp_like).__name__}: pass a TabularMDP, a "
        "(transitions, rewards[, initial]) tuple, a mapping or object with 'transitions' "
        "and 'rewards', or a toy-text Gymnasium environment"
    )


def check_mdp(mdp_like: Any, *, communicating: bool = True) -> TabularMDP:
    """Validate ``mdp_like`` and return it as a :class:`TabularMDP`.

    Raises ValueError (naming the offending entry and the fix) for invalid arrays and, if
    ``communicating`` (the default; the learning guarantees need it), for an MDP in
    which some state cannot reach another. Emits :class:`MDPWarning` for valid but
    suspicious MDPs: constant rewards, or states that the start law never reaches.
    """
    mdp = _to_mdp(mdp_like)
    if communicating:
        require_communicating(mdp)
    r = mdp.rewards
    if r.max() == r.min():
        warnings.warn(
            f"every mean reward equals {r.max():g}: every policy is optimal and regret is 0",
            MDPWarning,
            stacklevel=2,
        )
    adj = np.any(mdp.transitions > 0, axis=1)
    assert mdp.initial is not None  # a TabularMDP always has its start law
    seen = mdp.initial > 0
    frontier = seen.copy()
    while frontier.any():
        frontier = np.any(adj[frontier], axis=0) & ~seen
        seen |= frontier
    if not seen.all():
        lost = np.flatnonzero(~seen)
        warnings.warn(
            f"states {lost.tolist()} are unreachable from the initial distribution: they "
            "only inflate S in the confidence bounds; drop them or widen initial",
            MDPWarning,
            stacklevel=2,
        )
    return mdp
