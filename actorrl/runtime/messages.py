"""The typed messages of the runtime, identical for every transport, and their encoding.

One encoding (compact JSON via msgspec, tagged by message type) is used on the wire and
for the byte counts in-process. *Protocol* messages are those of the modelled algorithm
and are what ``res.messages`` / ``res.bytes`` count; *control* messages only drive the
exact simulation of simulated time (``res.control_messages``).
"""

from __future__ import annotations

from typing import ClassVar

import msgspec
import numpy as np


class Message(msgspec.Struct, tag=True, frozen=True, array_like=False):
    """Base of every message; ``KIND`` names it in the accounting."""

    KIND: ClassVar[str] = ""
    PROTOCOL: ClassVar[bool] = True


class Policy(Message, frozen=True):
    """Coordinator → agents: the policy and ``N_k`` of epoch ``epoch``."""

    KIND: ClassVar[str] = "policy"
    epoch: int
    time: float
    policy: list[int]
    visits: list[list[int]]


class SyncRequest(Message, frozen=True):
    """Agent → coordinator: its step completing at ``time`` met the trigger."""

    KIND: ClassVar[str] = "sync_request"
    epoch: int
    agent: int
    time: float


class Pause(Message, frozen=True):
    """Coordinator → agent: stop epoch ``epoch`` after the steps completed by ``until``."""

    KIND: ClassVar[str] = "pause"
    epoch: int
    until: float


class Counts(Message, frozen=True):
    """Agent → coordinator: the samples of its epoch, sparse.

    ``transitions`` rows are ``[s, a, s_next, count]``, ``rewards`` rows ``[s, a, sum]``.
    """

    KIND: ClassVar[str] = "counts"
    epoch: int
    agent: int
    steps: int
    transitions: list[tuple[int, int, int, int]]
    rewards: list[tuple[int, int, float]]


class Advance(Message, frozen=True):
    """Control: run tentative steps completing by ``until``; ``upload`` → commit them all
    and send :class:`Counts` (a scheduled sync) instead of :class:`Progress`."""

    KIND: ClassVar[str] = "advance"
    PROTOCOL: ClassVar[bool] = False
    epoch: int
    until: float
    upload: bool = False


class Progress(Message, frozen=True):
    """Control: where an agent's tentative steps got to; ``trigger`` is the completion time
    of its triggering step, if one triggered."""

    KIND: ClassVar[str] = "progress"
    PROTOCOL: ClassVar[bool] = False
    epoch: int
    agent: int
    time: float
    trigger: float | None = None


class Finish(Message, frozen=True):
    """Control: the run ends; keep the steps completed by ``until`` and report."""

    KIND: ClassVar[str] = "finish"
    PROTOCOL: ClassVar[bool] = False
    until: float


class Report(Message, frozen=True):
    """Control: an agent's final figures."""

    KIND: ClassVar[str] = "report"
    PROTOCOL: ClassVar[bool] = False
    agent: int
    steps: int
    triggers: int
    wasted_steps: int
    regret: list[float]
    pseudo_regret: list[float]


AnyMessage = Policy | SyncRequest | Pause | Counts | Advance | Progress | Finish | Report

_encoder = msgspec.json.Encoder()
_decoder = msgspec.json.Decoder(AnyMessage)


def encode(message: Message) -> bytes:
    """The wire form of ``message``."""
    return _encoder.encode(message)


def decode(data: bytes) -> Message:
    """A message from its wire form (raises ``msgspec.ValidationError`` on bad input)."""
    return _decoder.decode(data)


def counts_message(
    epoch: int, agent: int, steps: int, transitions: np.ndarray, reward_sums: np.ndarray
) -> Counts:
    """A sparse :class:`Counts` from dense ``(S, A, S)`` counts and ``(S, A)`` reward sums."""
    idx = np.argwhere(transitions)
    rows = np.column_stack([idx, transitions[tuple(idx.T)]]).tolist()
    visited = np.argwhere(transitions.sum(axis=2))
    rewards = [(int(s), int(a), float(reward_sums[s, a])) for s, a in visited]
    return Counts(epoch, agent, steps, [tuple(r) for r in rows], rewards)


def add_counts(message: Counts, transitions: np.ndarray, reward_sums: np.ndarray) -> None:
    """Add a :class:`Counts` message's samples to dense arrays in place."""
    if message.transitions:
        rows = np.asarray(message.transitions, dtype=np.int64)
        np.add.at(transitions, (rows[:, 0], rows[:, 1], rows[:, 2]), rows[:, 3])
    for s, a, total in message.rewards:
        reward_sums[s, a] += total
