"""The result of one simulated run, identical in shape for every engine."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from fractions import Fraction
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from actorrl.config import RunConfig


def theorem2_bound(agents: int, n_states: int, n_actions: int, samples: float) -> float:
    """Theorem 2's bound ``1 + 2MAS + MAS log2(MT)`` on dist-UCRL's sync rounds, with
    ``samples`` the total number of samples ``MT`` (its proof only uses that total)."""
    mas = agents * n_actions * n_states
    return 1.0 + 2.0 * mas + mas * math.log2(max(samples, 1.0))


def _mean_rows(values: np.ndarray) -> np.ndarray:
    rows = values[~np.isnan(values).all(axis=1)] if values.size else values
    return rows.mean(axis=0)


def checkpoint_times(horizon: float, n_checkpoints: int) -> np.ndarray:
    """Up to ``n_checkpoints`` evenly spaced whole simulated times, the last at ``horizon``.

    Times are whole numbers (so that with unit speeds they fall exactly on steps) except
    the final one, which is ``horizon`` itself.
    """
    n = max(1, min(n_checkpoints, int(horizon)))
    times = np.ceil(np.linspace(horizon / n, horizon, n))
    times[-1] = horizon
    return np.unique(times)


def policy_dtype(n_actions: int) -> np.dtype:
    """The smallest signed integer type holding every action of ``n_actions``: what runs
    store their policies in (int8 up to 128 actions), one byte a state rather than eight."""
    for dtype in (np.int8, np.int16, np.int32):
        if n_actions - 1 <= np.iinfo(dtype).max:
            return np.dtype(dtype)
    return np.dtype(np.int64)


@dataclass(frozen=True, eq=False, repr=False)
class SimulationResult:
    """What a run produced.

    ``regret`` and ``pseudo_regret`` have shape ``(M, C)``: agent ``i``'s cumulative
    realized (resp. expected-reward) regret ``rho* n_i(t) - R_i(t)`` at each simulated time
    ``checkpoints[c]``, where ``n_i(t)`` counts the steps it completed by ``t``.
    ``average_regret`` is their mean over agents, the paper's ``Delta / M``.
    Sync ``k`` (0-based) happened at simulated time ``sync_times[k]`` after
    ``sync_samples[k]`` samples in total, and installed ``policies[k]``, which the run's
    ``learner`` (with ``learner_params``) computed (``policies`` has the dtype of
    :func:`policy_dtype`: int8 for up to 128 actions). ``config`` is the run's validated
    :class:`~actorrl.config.RunConfig` (``None`` for a run not started by
    :func:`actorrl.simulate` or a sweep, such as a served HTTP run).

    With constant speeds, times are exact: each is a multiple of ``1 / ticks_per_unit``,
    reported as the nearest float; :meth:`exact_times` gives the exact values
    (``ticks_per_unit`` is 0 for random durations, whose times are float sums).
    """

    algorithm: str
    engine: str
    mode: str
    agents: int
    horizon: float
    seed: int
    n_states: int
    n_actions: int
    optimal_gain: float
    checkpoints: np.ndarray
    regret: np.ndarray
    pseudo_regret: np.ndarray
    sync_times: np.ndarray
    sync_samples: np.ndarray
    policies: np.ndarray
    steps: np.ndarray
    triggers: np.ndarray
    evi_iterations: np.ndarray
    messages: dict[str, int] = field(default_factory=dict)
    bytes: dict[str, int] = field(default_factory=dict)
    control_messages: dict[str, int] = field(default_factory=dict)
    wasted_steps: int = 0
    trigger: str = "paper"
    speeds: np.ndarray | None = None
    ticks_per_unit: int = 1
    learner: str = "paper"
    learner_params: dict[str, float] = field(default_factory=dict)
    details: dict = field(default_factory=dict)
    config: RunConfig | None = None

    def __repr__(self) -> str:
        final = float(self.average_regret[-1]) if self.regret.size else float("nan")
        return (
            f"SimulationResult({self.algorithm!r}, engine={self.engine!r}, mode={self.mode!r}, "
            f"agents={self.agents}, horizon={self.horizon:g}, seed={self.seed}, "
            f"sync_rounds={self.sync_rounds}, average_regret[-1]={final:.1f})"
        )

    @property
    def sync_rounds(self) -> int:
        """Number of synchronisations (epochs), the initial one included."""
        return int(self.sync_times.shape[0])

    @property
    def average_regret(self) -> np.ndarray:
        """Per-agent average realized regret ``Delta(t) / M`` at each checkpoint (over
        the agents that reported: a lost agent's row is NaN)."""
        return _mean_rows(self.regret)

    @property
    def average_pseudo_regret(self) -> np.ndarray:
        """Per-agent average pseudo regret at each checkpoint."""
        return _mean_rows(self.pseudo_regret)

    @property
    def total_messages(self) -> int:
        return int(sum(self.messages.values()))

    @property
    def total_bytes(self) -> int:
        return int(sum(self.bytes.values()))

    @property
    def evi_capped(self) -> int:
        """How many EVI calls stopped at the iteration cap instead of converging."""
        return int(np.count_nonzero(self.evi_iterations < 0))

    @property
    def theorem2_applies(self) -> bool:
        """Whether Theorem 2 bounds this run's rounds (dist-UCRL with the paper's trigger)."""
        return self.algorithm in ("dist-ucrl", "ucrl2") and self.trigger == "paper"

    def theorem2_bound(self) -> float:
        """Theorem 2's bound for this run's ``M``, ``S``, ``A`` and total samples (``MT``
        at unit speeds)."""
        samples = float(self.steps.sum())
        return theorem2_bound(self.agents, self.n_states, self.n_actions, samples)

    def exact_times(self, times=None) -> list[Fraction]:
        """The exact simulated times (of the syncs unless ``times`` is given) as
        fractions: the multiples of ``1 / ticks_per_unit`` the floats stand for, or the
        floats themselves for random durations."""
        values = self.sync_times if times is None else np.asarray(times, dtype=np.float64)
        d = self.ticks_per_unit
        if not d:
            return [Fraction(float(t)) for t in values]
        return [Fraction(round(Fraction(float(t)) * d), d) for t in values]

    def rounds_until(self, times: np.ndarray) -> np.ndarray:
        """Number of syncs that happened at or before each of ``times``."""
        return np.searchsorted(self.sync_times, np.asarray(times), side="right")
