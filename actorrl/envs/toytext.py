"""Tabular MDPs from Gymnasium toy-text environments (FrozenLake, Taxi, CliffWalking, ...).

Any environment whose unwrapped object exposes ``P[s][a] = [(prob, next_state, reward,
terminated), ...]`` and discrete ``observation_space.n`` / ``action_space.n`` works;
Gymnasium itself is never imported.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np

from actorrl.envs.mdp import TabularMDP


def _space_size(env: Any, base: Any, attr: str) -> int:
    for obj in (base, env):
        space = getattr(obj, attr, None)
        n = getattr(space, "n", None)
        if n is not None:
            return int(n)
    raise ValueError(
        f"the environment has no discrete {attr} with an integer .n: from_gymnasium needs "
        "a toy-text style environment (Discrete observation and action spaces)"
    )


def from_gymnasium(
    env: Any,
    *,
    reward_range: tuple[float, float] | Literal["auto"] | None = None,
    prune_unreachable: bool = False,
    deterministic_rewards: bool | None = None,
    name: str | None = None,
) -> TabularMDP:
    """The continuing tabular MDP of a toy-text environment's ``P`` table.

    * Duplicate successors are merged; the mean reward of ``(s, a)`` is the
      probability-weighted reward of its outcomes.
    * An outcome with ``terminated=True`` becomes a restart: its probability mass goes to
      the initial distribution (``env.unwrapped.initial_state_distrib`` if present, else
      uniform), so the MDP is continuing. States entered only by terminating
      transitions (FrozenLake's holes and goal) thus become unreachable: pass
      ``prune_unreachable=True`` to keep only the states reachable from the start
      distribution (``state_names`` then holds each kept state's original index).
    * Rewards must lie in [0, 1]. Otherwise pass ``reward_range=(lo, hi)`` to rescale
      every reward affinely, ``(reward - lo) / (hi - lo)``, or ``"auto"`` for the
      observed minimum and maximum.
    * ``deterministic_rewards=None`` sets it to True iff every ``(s, a)``'s outcomes share
      one reward (Taxi), so reward draws equal the means.
    """
    base = getattr(env, "unwrapped", env)
    table = getattr(base, "P", None)
    if table is None:
        raise ValueError(
            f"{type(base).__name__} has no P table: from_gymnasium needs "
            "env.unwrapped.P[s][a] = [(prob, next_state, reward, terminated), ...]"
        )
    n_states = _space_size(env, base, "observation_space")
    n_actions = _space_size(env, base, "action_space")
    dist = getattr(base, "initial_state_distrib", None)
    initial = np.full(n_states, 1.0 / n_states) if dist is None else np.asarray(dist, dtype=float)
    if initial.shape != (n_states,):
        raise ValueError(f"initial_state_distrib has shape {initial.shape}, expected ({n_states},)")
    if not (np.isfinite(initial).all() and (initial >= 0).all() and initial.sum() > 0):
        raise ValueError("initial_state_distrib must be non-negative with a positive sum")
    initial = initial / initial.sum()

    p = np.zeros((n_states, n_actions, n_states))
    restart = np.zeros((n_states, n_actions))
    outcomes: list[tuple[int, int, float, float]] = []
    for s in range(n_states):
        try:
            row = table[s]
        except (KeyError, IndexError):
            raise ValueError(f"P has no entry for state {s} (expected 0..{n_states - 1})") from None
        for a in range(n_actions):
            try:
                entries = row[a]
            except (KeyError, IndexError):
                raise ValueError(f"P[{s}] has no entry for action {a}") from None
            for entry in entries:
                prob, nxt, reward, terminated = entry[:4]
                prob, nxt = float(prob), int(nxt)
                if not 0 <= nxt < n_states:
                    raise ValueError(f"P[{s}][{a}] has next state {nxt} outside 0..{n_states - 1}")
                if terminated:
                    restart[s, a] += prob
                else:
                    p[s, a, nxt] += prob
                outcomes.append((s, a, prob, float(reward)))
    if not outcomes:
        raise ValueError("the P table lists no outcomes: every P[s][a] must be non-empty")
    p += restart[:, :, None] * initial[None, None, :]

    out = np.array(outcomes, dtype=float).reshape(-1, 4)
    s_idx, a_idx = out[:, 0].astype(int), out[:, 1].astype(int)
    probs, rewards = out[:, 2], out[:, 3]
    lo_seen, hi_seen = float(rewards.min()), float(rewards.max())
    if reward_range == "auto":
        lo, hi = (lo_seen, hi_seen) if hi_seen > lo_seen else (min(lo_seen, 0.0), max(hi_seen, 1.0))
    elif reward_range is None:
        lo, hi = 0.0, 1.0
        if lo_seen < 0.0 or hi_seen > 1.0:
            raise ValueError(
                f"the environment's rewards span [{lo_seen:g}, {hi_seen:g}], outside [0, 1]: "
                f"pass reward_range=({lo_seen:g}, {hi_seen:g}) (or 'auto') to rescale them "
                "affinely to [0, 1]"
            )
    else:
        lo, hi = (float(x) for x in reward_range)
        if not hi > lo:
            raise ValueError(f"reward_range = {reward_range!r} needs lo < hi")
        if lo_seen < lo or hi_seen > hi:
            raise ValueError(
                f"the environment's rewards span [{lo_seen:g}, {hi_seen:g}], outside "
                f"reward_range = ({lo:g}, {hi:g}): widen reward_range"
            )
    scaled = (rewards - lo) / (hi - lo)
    r = np.zeros((n_states, n_actions))
    mass = np.zeros((n_states, n_actions))
    np.add.at(r, (s_idx, a_idx), probs * scaled)
    np.add.at(mass, (s_idx, a_idx), probs)
    r = np.clip(r / np.where(mass > 0, mass, 1.0), 0.0, 1.0)
    if deterministic_rewards is None:
        spread = np.zeros((n_states, n_actions))
        np.maximum.at(spread, (s_idx, a_idx), np.abs(scaled - r[s_idx, a_idx]))
        deterministic_rewards = bool((spread <= 1e-12).all())

    names = tuple(str(s) for s in range(n_states))
    if prune_unreachable:
        keep = _reachable_from(p, initial > 0)
        p = p[np.ix_(keep, np.arange(n_actions), keep)]
        r, initial = r[keep], initial[keep]
        names = tuple(names[s] for s in np.flatnonzero(keep))
    label = name if name is not None else _env_name(env, base)
    return TabularMDP(
        p,
        r,
        initial,
        deterministic_rewards=deterministic_rewards,
        name=label,
        state_names=names,
        action_names=tuple(f"a{a}" for a in range(n_actions)),
    )


def _reachable_from(p: np.ndarray, start: np.ndarray) -> np.ndarray:
    adj = np.any(p > 0, axis=1)
    seen = start.copy()
    frontier = seen.copy()
    while frontier.any():
        frontier = np.any(adj[frontier], axis=0) & ~seen
        seen |= frontier
    return seen


def _env_name(env: Any, base: Any) -> str:
    spec = getattr(env, "spec", None) or getattr(base, "spec", None)
    env_id = getattr(spec, "id", None)
    return str(env_id) if env_id else type(base).__name__
