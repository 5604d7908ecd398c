"""The tabular MDP value type and its validation.

A :class:`TabularMDP` is immutable: its arrays are float64, C-contiguous, private copies
of the inputs and read-only, so an MDP can be shared freely between agents, engines and
threads. Every check of the constructor raises :class:`ValueError` with a message that
names the offending entry and says how to fix it.
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

#: Rows of ``transitions`` and ``initial`` must sum to 1 within this absolute tolerance.
SUM_TOLERANCE = 1e-9
_TOL = "1e-9"

_FIX_ROWS = "normalise each row P[s, a, :] to sum to 1 (e.g. P / P.sum(axis=2, keepdims=True))"
_FIX_REWARDS = (
    "mean rewards must lie in [0, 1]: rescale them affinely, r01 = (r - r_min) / (r_max - r_min)"
)


def _as_float_array(value: Any, what: str) -> np.ndarray:
    """A private, C-contiguous float64 copy of ``value``; ValueError if not numeric."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", np.exceptions.ComplexWarning)
            array = np.array(value, dtype=np.float64, copy=True, order="C")
    except (TypeError, ValueError, np.exceptions.ComplexWarning) as exc:
        raise ValueError(
            f"{what} could not be converted to a float array ({exc}): pass a numeric "
            "array or a nested list of real numbers with a regular shape"
        ) from exc
    return array


def _index(idx: tuple[int, ...] | np.ndarray) -> str:
    return ", ".join(str(int(i)) for i in idx)


def _more(count: int, noun: str) -> str:
    return f" (and {count - 1} more {noun})" if count > 1 else ""


def _check_finite(array: np.ndarray, what: str) -> None:
    bad = np.argwhere(~np.isfinite(array))
    if len(bad):
        idx = tuple(bad[0])
        raise ValueError(
            f"{what}[{_index(idx)}] is {float(array[idx])}{_more(len(bad), 'entries')}: "
            f"every entry of {what} must be a finite number"
        )


def _check_transitions(p: np.ndarray) -> None:
    if p.ndim != 3:
        raise ValueError(
            f"transitions must be a 3-D array of shape (S, A, S) indexed P[s, a, s'], "
            f"got {p.ndim}-D shape {p.shape}"
        )
    s, a, s2 = p.shape
    if s < 1 or a < 1:
        raise ValueError(
            f"transitions has shape {p.shape}: an MDP needs at least one state and one action"
        )
    if s2 != s:
        raise ValueError(
            f"transitions has shape {p.shape}: the first and last axes must both be the "
            f"number of states S (P[s, a, s'] with s, s' < S), got {s} and {s2}"
        )
    _check_finite(p, "transitions")
    neg = np.argwhere(p < 0)
    if len(neg):
        idx = tuple(neg[0])
        more = _more(len(neg), "entries")
        raise ValueError(
            f"transitions[{_index(idx)}] = {float(p[idx])!r} is negative{more}: "
            "transition probabilities must be >= 0"
        )
    sums = p.sum(axis=2)
    off = np.argwhere(np.abs(sums - 1.0) > SUM_TOLERANCE)
    if len(off):
        i, j = off[0]
        raise ValueError(
            f"transitions[{i}, {j}, :] sums to {sums[i, j]:.12g}, not 1 (tolerance "
            f"{_TOL}){_more(len(off), 'rows')}: {_FIX_ROWS}"
        )


def _check_rewards(r: np.ndarray, n_states: int, n_actions: int) -> None:
    if r.shape != (n_states, n_actions):
        raise ValueError(
            f"rewards must have shape (S, A) = ({n_states}, {n_actions}) to match "
            f"transitions, got shape {r.shape}: give one mean reward r[s, a] per pair"
        )
    _check_finite(r, "rewards")
    out = np.argwhere((r < 0) | (r > 1))
    if len(out):
        i, j = out[0]
        raise ValueError(
            f"rewards[{i}, {j}] = {float(r[i, j])!r} is outside [0, 1]"
            f"{_more(len(out), 'entries')}: {_FIX_REWARDS}"
        )


def _check_initial(q: np.ndarray, n_states: int) -> None:
    if q.shape != (n_states,):
        raise ValueError(
            f"initial must be a distribution over the S = {n_states} states, shape "
            f"({n_states},), got shape {q.shape} (pass None for the uniform distribution)"
        )
    _check_finite(q, "initial")
    neg = np.flatnonzero(q < 0)
    if len(neg):
        raise ValueError(
            f"initial[{neg[0]}] = {float(q[neg[0]])!r} is negative{_more(len(neg), 'entries')}: "
            "initial probabilities must be >= 0"
        )
    total = q.sum()
    if abs(total - 1.0) > SUM_TOLERANCE:
        raise ValueError(
            f"initial sums to {total:.12g}, not 1 (tolerance {_TOL}): "
            "normalise it, initial / initial.sum()"
        )


def _names(value: Sequence[str] | None, count: int, what: str, prefix: str) -> tuple[str, ...]:
    if value is None:
        return tuple(f"{prefix}{i}" for i in range(count))
    if isinstance(value, str):
        raise ValueError(f"{what} must be a sequence of {count} strings, not a single string")
    names = tuple(value)
    if len(names) != count:
        raise ValueError(f"{what} must name all {count} of them, got {len(names)} names")
    for i, name in enumerate(names):
        if not isinstance(name, str):
            raise ValueError(f"{what}[{i}] = {name!r} is not a string: names must be str")
    if len(set(names)) != count:
        dup = next(n for n in names if names.count(n) > 1)
        raise ValueError(f"{what} must be distinct, {dup!r} appears more than once")
    return names


@dataclass(frozen=True, eq=False, repr=False)
class TabularMDP:
    """A finite MDP: ``S`` states, ``A`` actions, transitions, mean rewards, start law.

    Attributes:
        transitions: ``(S, A, S)`` float64, ``P[s, a, s']``; every row sums to 1.
        rewards: ``(S, A)`` mean rewards in ``[0, 1]``.
        initial: ``(S,)`` initial-state distribution (uniform when given ``None``).
        deterministic_rewards: if True a reward draw equals its mean, otherwise it is
            Bernoulli(``rewards[s, a]``).
        name: a short label.
        state_names, action_names: distinct labels (default ``s0, s1, ...`` and
            ``a0, a1, ...``).

    The arrays are private read-only copies (``flags.writeable`` is False); the inputs
    are never modified. Row sums are checked, not renormalised.
    """

    transitions: np.ndarray
    rewards: np.ndarray
    initial: np.ndarray | None = None
    deterministic_rewards: bool = False
    name: str = "custom"
    state_names: tuple[str, ...] | None = None
    action_names: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        p = _as_float_array(self.transitions, "transitions")
        _check_transitions(p)
        n_states, n_actions = p.shape[0], p.shape[1]
        r = _as_float_array(self.rewards, "rewards")
        _check_rewards(r, n_states, n_actions)
        if self.initial is None:
            q = np.full(n_states, 1.0 / n_states)
        else:
            q = _as_float_array(self.initial, "initial")
            _check_initial(q, n_states)
        if not isinstance(self.deterministic_rewards, bool | np.bool_):
            raise ValueError(
                f"deterministic_rewards must be a bool, got {self.deterministic_rewards!r}"
            )
        if not isinstance(self.name, str):
            raise ValueError(f"name must be a string, got {self.name!r}")
        states = _names(self.state_names, n_states, "state_names", "s")
        actions = _names(self.action_names, n_actions, "action_names", "a")
        for array in (p, r, q):
            array.flags.writeable = False
        set_ = object.__setattr__
        set_(self, "transitions", p)
        set_(self, "rewards", r)
        set_(self, "initial", q)
        set_(self, "deterministic_rewards", bool(self.deterministic_rewards))
        set_(self, "state_names", states)
        set_(self, "action_names", actions)

    @property
    def n_states(self) -> int:
        """The number of states ``S``."""
        return int(self.transitions.shape[0])

    @property
    def n_actions(self) -> int:
        """The number of actions ``A``."""
        return int(self.transitions.shape[1])

    def render(self, policy: Sequence[int] | np.ndarray | None = None) -> str:
        """A short text summary; with ``policy`` (one action per state) also its actions."""
        state_names, action_names = self._labels()
        lines = [
            f"{type(self).__name__} {self.name!r}: {self.n_states} states, "
            f"{self.n_actions} actions ({', '.join(action_names)}), "
            f"{'deterministic' if self.deterministic_rewards else 'Bernoulli'} rewards in "
            f"[{self.rewards.min():.4g}, {self.rewards.max():.4g}]"
        ]
        if policy is not None:
            actions = _policy_array(policy, self.n_states, self.n_actions)
            lines += [
                f"  {state_names[s]}: {action_names[a]}" for s, a in enumerate(actions)
            ]
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """Plain lists and scalars (JSON/msgpack friendly); inverse of :meth:`from_dict`."""
        state_names, action_names = self._labels()
        assert self.initial is not None  # set by __post_init__
        return {
            "transitions": self.transitions.tolist(),
            "rewards": self.rewards.tolist(),
            "initial": self.initial.tolist(),
            "deterministic_rewards": self.deterministic_rewards,
            "name": self.name,
            "state_names": list(state_names),
            "action_names": list(action_names),
        }

    def _labels(self) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """The state and action names (never None once constructed)."""
        assert self.state_names is not None and self.action_names is not None
        return self.state_names, self.action_names

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TabularMDP:
        """Rebuild (and re-validate) a :class:`TabularMDP` from :meth:`to_dict` output."""
        return TabularMDP(**data)

    def _key(self) -> tuple[Any, ...]:
        return tuple(
            (f.name, v.shape, v.tobytes()) if isinstance(v, np.ndarray) else (f.name, v)
            for f in dataclasses.fields(self)
            for v in (getattr(self, f.name),)
        )

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(name={self.name!r}, n_states={self.n_states}, "
            f"n_actions={self.n_actions})"
        )

    def __setstate__(self, state: dict[str, Any]) -> None:
        # Unpickled arrays come back writeable: freeze them again.
        for value in state.values():
            if isinstance(value, np.ndarray):
                value.flags.writeable = False
        self.__dict__.update(state)


def _policy_array(policy: Sequence[int] | np.ndarray, n_states: int, n_actions: int) -> np.ndarray:
    actions = np.asarray(policy)
    if actions.shape != (n_states,) or not np.issubdtype(actions.dtype, np.integer):
        raise ValueError(f"policy must be {n_states} integer actions, one per state")
    if actions.min() < 0 or actions.max() >= n_actions:
        raise ValueError(f"policy actions must lie in 0..{n_actions - 1}")
    return actions


def from_arrays(transitions: Any, rewards: Any, initial: Any = None, **kwargs: Any) -> TabularMDP:
    """A validated :class:`TabularMDP` from arrays or nested lists.

    ``transitions[s][a][s']`` are probabilities, ``rewards[s][a]`` mean rewards in
    [0, 1], ``initial`` an optional start distribution (uniform if None). Keyword
    arguments (``deterministic_rewards``, ``name``, ``state_names``, ``action_names``)
    are passed on. The inputs are copied, never modified.
    """
    return TabularMDP(transitions, rewards, initial, **kwargs)
