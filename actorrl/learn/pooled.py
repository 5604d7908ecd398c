"""What a synchronisation works from: every agent's samples pooled, and the run's keys.

:class:`PooledCounts` is how the engines keep the pooled samples: dense counts for any
learner, plus ``N(s, a)`` and the counts by position in the environment's step table
(:func:`actorrl.kernels.step.step_table`), kept up to date as samples arrive, so that a
sparse learner lists the non-zeros in O(S A K) instead of scanning S x A x S.
:class:`Pooled` is what a learner's ``synchronize`` receives.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property

import numba as nb
import numpy as np

from actorrl.learn.sparse import support, support_of_positions


@dataclass(frozen=True, eq=False)
class Pooled:
    """The pooled statistics handed to a learner's ``synchronize`` (read-only arrays).

    Derived views (``visits``, ``support``) are computed once, on first use, or come
    from the engine's :class:`PooledCounts` already up to date.
    """

    transitions: np.ndarray
    """int64 ``(S, A, S)``: how often each ``(s, a)`` led to each next state."""
    reward_sums: np.ndarray
    """float64 ``(S, A)``: the rewards collected in each pair."""
    agents: int
    """``M``: the agents sharing the data."""
    total: float
    """The number of samples pooled, ``M t``."""
    seed: int
    """The run's seed: with ``epoch``, the only key of any random draw."""
    epoch: int
    """``k``: the number of synchronisations before this one."""
    max_iter: int
    """The planner's iteration cap."""
    params: Mapping[str, float]
    """The learner's parameters, defaults filled in."""
    counts: PooledCounts | None = field(default=None, repr=False)
    """The engine's structure behind ``transitions``, if it keeps one."""

    @property
    def n_states(self) -> int:
        return self.transitions.shape[0]

    @property
    def n_actions(self) -> int:
        return self.transitions.shape[1]

    @cached_property
    def visits(self) -> np.ndarray:
        """int64 ``(S, A)``: ``N(s, a)``."""
        if self.counts is not None:
            return self.counts.visits
        return self.transitions.sum(axis=2)

    @cached_property
    def support(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The non-zero counts as ``(indptr, next_states, counts)``: pair ``i = s A + a``
        owns entries ``indptr[i]:indptr[i + 1]``, next states increasing
        (:func:`actorrl.learn.sparse.support`)."""
        if self.counts is not None and self.counts.exact_positions:
            counts = self.counts
            return support_of_positions(counts.offsets, counts.next_states, counts.positions)
        return support(self.transitions)

    @property
    def density(self) -> float:
        """The fraction of non-zero counts."""
        return self.support[1].shape[0] / max(1, self.transitions.size)


class PooledCounts:
    """Pooled samples of an MDP whose :func:`~actorrl.kernels.step.step_table` lists the
    next states ``next_states`` (pair ``i = s A + a``: entries ``offsets[i]:offsets[i+1]``).
    """

    def __init__(self, offsets: np.ndarray, next_states: np.ndarray, n_states: int,
                 n_actions: int) -> None:
        self.offsets = offsets
        self.next_states = next_states
        self.transitions = np.zeros((n_states, n_actions, n_states), dtype=np.int64)
        self.positions = np.zeros(next_states.shape, dtype=np.int64)
        self.reward_sums = np.zeros((n_states, n_actions))
        self.visits = np.zeros((n_states, n_actions), dtype=np.int64)
        self.total = 0
        self.exact_positions = True
        """False once a sample reached a next state outside the step table's rows (not
        possible for samples of the MDP): the sparse views then scan the dense counts."""

    def add(self, rows: np.ndarray, pairs: np.ndarray, sums: np.ndarray, steps: int) -> None:
        """Add sparse ``[s, a, s_next, count]`` rows and ``[s, a]`` reward sums."""
        inside = _add_rows(rows, pairs, sums, self.offsets, self.next_states,
                           self.transitions, self.positions, self.visits, self.reward_sums)
        self.exact_positions = self.exact_positions and inside
        self.total += steps

    def restore(self, transitions: np.ndarray, reward_sums: np.ndarray, total: int) -> None:
        """Start from dense counts (a resumed run's durable state)."""
        self.transitions[:] = 0
        self.positions[:] = 0
        self.visits[:] = 0
        self.reward_sums[:] = 0.0
        self.total = 0
        self.exact_positions = True
        s, a, s2 = np.nonzero(transitions)
        rows = np.stack([s, a, s2, transitions[s, a, s2]], axis=1).astype(np.int64)
        ps, pa = np.nonzero(reward_sums)
        self.add(rows.reshape(-1, 4), np.stack([ps, pa], axis=1).astype(np.int64),
                 reward_sums[ps, pa].astype(np.float64), int(total))

    def pooled(self, agents: int, seed: int, epoch: int, max_iter: int,
               params: Mapping[str, float]) -> Pooled:
        """What a learner's ``synchronize`` receives now."""
        return Pooled(self.transitions, self.reward_sums, agents, float(self.total), seed,
                      epoch, max_iter, params, counts=self)


@nb.njit(cache=True)
def _add_rows(rows, pairs, sums, offsets, next_states, transitions, positions, visits,
              reward_sums) -> bool:
    """Add the rows to every view; False if a next state is not in its pair's row."""
    inside = True
    n_actions = visits.shape[1]
    for k in range(rows.shape[0]):
        s, a, s2, count = rows[k, 0], rows[k, 1], rows[k, 2], rows[k, 3]
        transitions[s, a, s2] += count
        visits[s, a] += count
        i = s * n_actions + a
        lo = offsets[i]
        hi = offsets[i + 1]
        j = lo + np.searchsorted(next_states[lo:hi], s2)
        if j < hi and next_states[j] == s2:
            positions[j] += count
        else:
            inside = False
    for j in range(pairs.shape[0]):
        reward_sums[pairs[j, 0], pairs[j, 1]] += sums[j]
    return inside


class PooledSamples:
    """A mixin for whoever pools samples in a :class:`PooledCounts` named ``counts``
    (the coordinator, a gossip peer): its dense views by name."""

    counts: PooledCounts

    @property
    def transitions(self) -> np.ndarray:
        """The pooled next-state counts ``(S, A, S)``."""
        return self.counts.transitions

    @property
    def reward_sums(self) -> np.ndarray:
        """The pooled reward sums ``(S, A)``."""
        return self.counts.reward_sums

    @property
    def total(self) -> int:
        """The number of samples pooled."""
        return self.counts.total

