"""Visit, transition and reward statistics, and merging of per-agent deltas."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class SampleCounts:
    """Transition counts ``(S, A, S)`` and reward sums ``(S, A)`` of a set of samples."""

    transitions: np.ndarray
    reward_sums: np.ndarray

    @classmethod
    def empty(cls, n_states: int, n_actions: int) -> SampleCounts:
        return cls(
            np.zeros((n_states, n_actions, n_states), dtype=np.int64),
            np.zeros((n_states, n_actions), dtype=np.float64),
        )

    @property
    def visits(self) -> np.ndarray:
        """``N(s, a)``: the number of samples of each pair."""
        return self.transitions.sum(axis=2)

    @property
    def total(self) -> int:
        """Number of samples."""
        return int(self.transitions.sum())

    def merge(self, delta: SampleCounts) -> None:
        """Add another set of samples (an agent's epoch delta) in place."""
        if delta.transitions.shape != self.transitions.shape:
            raise ValueError(
                f"cannot merge counts of shape {delta.transitions.shape} into "
                f"{self.transitions.shape}: both must be (S, A, S) of the same MDP"
            )
        self.transitions += delta.transitions
        self.reward_sums += delta.reward_sums

    def copy(self) -> SampleCounts:
        return SampleCounts(self.transitions.copy(), self.reward_sums.copy())
