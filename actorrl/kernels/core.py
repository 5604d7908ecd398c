"""An agent's compiled core: every table its chunk kernels read or write, in one struct.

The actor runtime calls the step kernels of :mod:`actorrl.kernels.chunk` a few times per
agent and sync round. Each call's own work is often a few hundred steps, so what a call
costs before it starts matters: numba checks the type of every argument (about 0.15 µs
an array) and unboxes it. Here the agent's twenty tables travel as one
:class:`AgentTables` struct (a numba structref: one pointer to unbox, the arrays shared
with the Python objects that hold them), and :func:`entries` hands out the compiled
functions for the struct's type, which skips the per-call type dispatch: a call costs
about 0.5 µs instead of 3.5 µs. The kernels below only unpack the struct and call the
chunk kernels, so every engine still runs the same steps.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numba as nb
import numpy as np
from numba.core import types
from numba.experimental import structref

from actorrl.kernels import chunk, digits

FIELDS = (
    # the environment's step table (shared by every agent of a run)
    "offsets", "next_states", "cdf", "mean_rewards", "bernoulli", "gain",
    # the agent's epoch: its policy, N_k, its visits, its trigger's (scale, share)
    "policy", "epoch_start", "epoch_visits", "visited", "trigger",
    # position, undo buffer, samples not uploaded yet, regret records
    "ints", "floats", "stride", "mark_states", "mark_times", "transitions", "reward_sums",
    "touched", "checkpoints", "progress", "regret", "pseudo_regret",
)


@structref.register
class AgentTablesType(types.StructRef):
    """numba's type of :class:`AgentTables`."""

    def preprocess_fields(self, fields):
        return tuple((name, types.unliteral(kind)) for name, kind in fields)


class AgentTables(structref.StructRefProxy):
    """The tables of :data:`FIELDS`, as numba sees them (build with :func:`tables`)."""


structref.define_proxy(AgentTables, AgentTablesType, list(FIELDS))


@nb.njit(cache=True)
def _new(offsets, next_states, cdf, mean_rewards, bernoulli, gain, policy, epoch_start,
         epoch_visits, visited, trigger, ints, floats, stride, mark_states, mark_times,
         transitions, reward_sums, touched, checkpoints, progress, regret, pseudo_regret):
    return AgentTables(offsets, next_states, cdf, mean_rewards, bernoulli, gain, policy,
                       epoch_start, epoch_visits, visited, trigger, ints, floats, stride,
                       mark_states, mark_times, transitions, reward_sums, touched,
                       checkpoints, progress, regret, pseudo_regret)


def tables(**arrays) -> AgentTables:
    """The struct over the given arrays (every name of :data:`FIELDS`); the arrays are
    shared, not copied: the kernels' writes show in them, and theirs in the kernels."""
    return _new(*(arrays[name] for name in FIELDS))


@nb.njit(cache=True)
def advance(t, until: float, final: float) -> int:
    """:func:`~actorrl.kernels.chunk.run_chunk` of the agent: its stop reason."""
    return chunk.run_chunk(
        t.offsets, t.next_states, t.cdf, t.mean_rewards, t.bernoulli, t.policy,
        t.epoch_start, t.epoch_visits, t.visited, t.trigger[0], t.trigger[1], t.ints,
        t.floats,
        until, final, t.stride, t.mark_states, t.mark_times, t.transitions,
        t.reward_sums, t.touched, t.gain, t.checkpoints, t.progress, t.regret,
        t.pseudo_regret)


@nb.njit(cache=True)
def cut(t, until: float) -> int:
    """:func:`~actorrl.kernels.chunk.cut_back` of the agent (none if nothing is buffered):
    how many buffered steps were kept."""
    if t.ints[chunk.BUFFERED] == 0:
        return 0
    return chunk.cut_back(
        t.offsets, t.next_states, t.cdf, t.mean_rewards, t.bernoulli, t.policy, t.ints,
        t.floats, until, t.stride, t.mark_states, t.mark_times, t.transitions,
        t.reward_sums, t.checkpoints, t.progress)


@nb.njit(cache=True)
def cut_and_take(t, until: float):
    """:func:`~actorrl.kernels.chunk.cut_and_take` of the agent: ``(buffered, kept, rows,
    pairs, sums, steps, chars)``, with the upload's encoded length beyond the fixed part
    (:func:`~actorrl.kernels.digits.counts_chars`)."""
    buffered, keep, rows, pairs, sums, steps = chunk.cut_and_take(
        t.offsets, t.next_states, t.cdf, t.mean_rewards, t.bernoulli, t.policy, t.ints,
        t.floats, until, t.stride, t.mark_states, t.mark_times, t.transitions,
        t.reward_sums, t.checkpoints, t.progress, t.touched)
    chars = digits.counts_chars(t.ints[chunk.AGENT], steps, rows, pairs, sums)
    return buffered, keep, rows, pairs, sums, steps, chars


@nb.njit(cache=True)
def begin_epoch(t, policy: np.ndarray, visits: np.ndarray) -> None:
    """Take an epoch's policy and ``N_k`` (the arrays themselves: they are only read),
    and clear the epoch's visits (the pairs it listed, not all of them)."""
    t.policy = policy
    t.epoch_start = visits
    n_actions = t.epoch_visits.shape[1]
    for k in range(1, t.visited[0] + 1):
        pair = t.visited[k]
        t.epoch_visits[pair // n_actions, pair % n_actions] = 0
    t.visited[0] = 0


class Entries(NamedTuple):
    """The compiled entries of this module's kernels for one struct type."""

    advance: Callable
    cut: Callable
    cut_and_take: Callable
    begin_epoch: Callable


_entries: dict[types.Type, Entries] = {}


def entries(t: AgentTables) -> Entries:
    """The kernels' compiled entries for ``t``'s struct type (compiled or loaded from the
    cache the first time), called without numba's type dispatch.

    Nothing checks the arguments of such a call: an array of another dtype or layout
    would be misread. Their other arguments are floats, and for ``begin_epoch`` arrays
    of the struct's ``policy`` and ``epoch_start`` types (made so with
    ``np.ascontiguousarray(..., dtype=np.int64)``).
    """
    kind = t._numba_type_  # what nb.typeof(t) finds, without its dispatch
    found = _entries.get(kind)
    if found is None:
        f8 = types.float64
        policy, visits = kind.field_dict["policy"], kind.field_dict["epoch_start"]
        found = _entries[kind] = Entries(
            advance.compile((kind, f8, f8)), cut.compile((kind, f8)),
            cut_and_take.compile((kind, f8)), begin_epoch.compile((kind, policy, visits)))
    return found
