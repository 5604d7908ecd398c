"""The typed messages of the runtime, identical for every transport, and their encoding.

One encoding (compact JSON via msgspec, tagged by message type) is used on the wire and
for the byte counts in-process. In-process, array fields may hold numpy arrays (they
encode exactly as the equivalent lists); decoded messages hold lists.

*Protocol* messages are those of the modelled algorithm and are what ``res.messages`` /
``res.bytes`` count; *control* messages only drive the exact simulation of simulated
time (``res.control_messages``).
"""

from __future__ import annotations

import operator
from typing import TYPE_CHECKING, Annotated, ClassVar, Protocol

import msgspec
import numba as nb
import numpy as np

from actorrl.kernels import digits

MAX_INT = 2**53 - 1
"""The largest integer a message carries (JSON's safe integers): no count can overflow."""

Index = Annotated[int, msgspec.Meta(ge=0, le=MAX_INT)]
"""An epoch, agent, state, action or step count: never negative."""
Count = Annotated[int, msgspec.Meta(ge=1, le=MAX_INT)]
"""A sample count of an upload row: at least 1."""
Time = Annotated[float, msgspec.Meta(ge=0.0)]
"""A simulated time: never negative."""

if TYPE_CHECKING:  # in-process, these fields may also hold numpy arrays
    Indices = list[Index] | np.ndarray
    IndexTable = list[list[Index]] | np.ndarray
    Rows = list[tuple[Index, Index, Index, Count]] | np.ndarray
    Pairs = list[tuple[Index, Index]] | np.ndarray
    Times = list[Time] | np.ndarray
else:  # what msgspec decodes and validates
    Indices = list[Index]
    IndexTable = list[list[Index]]
    Rows = list[tuple[Index, Index, Index, Count]]
    Pairs = list[tuple[Index, Index]]
    Times = list[Time]


class Message(msgspec.Struct, tag=True, frozen=True, array_like=False,
              forbid_unknown_fields=True):
    """Base of every message; ``KIND`` names it in the accounting. Decoding refuses
    unknown fields, negative indices and integers beyond :data:`MAX_INT`."""

    KIND: ClassVar[str] = ""
    PROTOCOL: ClassVar[bool] = True


class Policy(Message, frozen=True):
    """Coordinator → agents: the policy and ``N_k`` of epoch ``epoch``."""

    KIND: ClassVar[str] = "policy"
    epoch: Index
    time: Time
    policy: Indices
    visits: IndexTable
    agents: Index | None = None  # the fleet's size M now (agents can be lost over HTTP)


class SyncRequest(Message, frozen=True):
    """Agent → coordinator: its step completing at ``time`` met the trigger."""

    KIND: ClassVar[str] = "sync_request"
    epoch: Index
    agent: Index
    time: Time


class Pause(Message, frozen=True):
    """Coordinator → agent: stop epoch ``epoch`` after the steps completed by ``until``."""

    KIND: ClassVar[str] = "pause"
    epoch: Index
    until: Time


class Counts(Message, frozen=True):
    """Agent → coordinator: the samples of its epoch, sparse.

    ``transitions`` rows are ``[s, a, s_next, count]``; ``reward_sums[j]`` is the sum of
    the rewards received at pair ``pairs[j] = [s, a]``.
    """

    KIND: ClassVar[str] = "counts"
    epoch: Index
    agent: Index
    steps: Index
    transitions: Rows
    pairs: Pairs
    reward_sums: Times


class Advance(Message, frozen=True):
    """Control: run tentative steps completing by ``until``; ``upload`` → commit them all
    and send :class:`Counts` (a scheduled sync) instead of :class:`Progress`."""

    KIND: ClassVar[str] = "advance"
    PROTOCOL: ClassVar[bool] = False
    epoch: Index
    until: Time
    upload: bool = False
    final: Time = 0.0  # no cut of this epoch comes before this time: steps by it are kept


class Progress(Message, frozen=True):
    """Control: where an agent's tentative steps got to; ``trigger`` is the completion time
    of its triggering step, if one triggered. For a server-side trigger (mod-UCRL2) it
    carries the completion ``times`` and ``pairs`` of the tentative steps."""

    KIND: ClassVar[str] = "progress"
    PROTOCOL: ClassVar[bool] = False
    epoch: Index
    agent: Index
    time: Time
    trigger: Time | None = None
    times: Times | None = None
    pairs: Pairs | None = None


class Finish(Message, frozen=True):
    """Control: the run (of simulated length ``horizon``) ends; keep the steps completed
    by ``until`` and report."""

    KIND: ClassVar[str] = "finish"
    PROTOCOL: ClassVar[bool] = False
    until: Time
    horizon: Time


class Report(Message, frozen=True):
    """Control: an agent's final figures."""

    KIND: ClassVar[str] = "report"
    PROTOCOL: ClassVar[bool] = False
    agent: Index
    steps: Index
    triggers: Index
    wasted_steps: Index
    regret: list[float]
    pseudo_regret: list[float]


class AgentState(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """An agent's position right after an upload of epoch ``epoch``: with the counter-based
    randomness, enough for a new process to continue its trajectory exactly."""

    epoch: int
    ints: list[int]
    floats: list[float]
    progress: list[float]
    regret: list[float]
    pseudo_regret: list[float]
    triggers: int
    wasted_steps: int


AnyMessage = Policy | SyncRequest | Pause | Counts | Advance | Progress | Finish | Report
AgentMessage = SyncRequest | Counts | Progress | Report
"""What an agent sends the coordinator."""

def encode_hook(obj: object) -> object:
    """msgspec's hook for numpy payloads: they encode as the equivalent lists."""
    if isinstance(obj, np.ndarray | np.generic):
        return obj.tolist()
    raise NotImplementedError(f"cannot encode {type(obj).__name__}")


_encoder = msgspec.json.Encoder(enc_hook=encode_hook)
_decoder = msgspec.json.Decoder(AnyMessage)
_EMPTY_COUNTS = len(_encoder.encode(Counts(0, 0, 0, [], [], [])))


def counts_size(counts: Counts, chars: int) -> int | None:
    """``len(encode(counts))`` from :func:`~actorrl.kernels.digits.counts_chars` of its
    tables (None where those could not be counted: ``chars`` is -1)."""
    if chars < 0:
        return None
    return _EMPTY_COUNTS + chars + len(str(counts.epoch)) - 1


def encode(message: Message) -> bytes:
    """The wire form of ``message``."""
    return _encoder.encode(message)


def decode(data: bytes) -> AnyMessage:
    """A message from its wire form (raises ``msgspec.ValidationError`` on bad input)."""
    return _decoder.decode(data)


def _digits(values: np.ndarray) -> int:
    """The total number of decimal digits of non-negative integers."""
    return int(digits.digit_count(np.ascontiguousarray(values, dtype=np.int64).reshape(-1)))


def _table(rows, width: int) -> np.ndarray:
    """An array of integer rows as it is (in-process), or made from decoded lists."""
    if type(rows) is np.ndarray:
        return rows
    return np.asarray(rows, dtype=np.int64).reshape(-1, width)


@nb.njit(cache=True)
def _counts_chars(heads, rows, row_lengths, pairs, pair_lengths) -> int:
    """The characters that :class:`Counts` messages' integers add to the encoding of
    ``Counts(0, 0, 0, [], [], [])``: the ``heads`` (epoch, agent, steps) of each, and
    their ``rows`` and ``pairs`` (concatenated; ``*_lengths`` rows of each message)."""
    return (digits.digit_count(heads.reshape(-1)) - heads.size
            + digits.table_chars(rows, int(np.count_nonzero(row_lengths)))
            + digits.table_chars(pairs, int(np.count_nonzero(pair_lengths))))


LARGE_TABLE = 512
"""A :class:`Policy` whose visits hold more entries is sized without encoding it."""


def encoded_size(message: Message) -> int:
    """``len(encode(message))``; a :class:`Policy` of large arrays is sized without
    encoding its tables (their digits are counted, compiled)."""
    visits = getattr(message, "visits", None)
    if (type(message) is not Policy or not isinstance(visits, np.ndarray)
            or visits.ndim != 2 or visits.size <= LARGE_TABLE):
        return len(_encoder.encode(message))
    assert isinstance(message, Policy)
    policy = np.asarray(message.policy, dtype=np.int64)
    bare = Policy(message.epoch, message.time, [], [], message.agents)
    n, width = visits.shape  # n rows of "[v,...,v]" and n - 1 commas inside "[]"
    return (len(_encoder.encode(bare)) + _digits(policy) + max(0, len(policy) - 1)
            + n * (width + 2) - 1 + _digits(visits))


def encoded_counts_size(batch: list[Counts]) -> int:
    """``sum(len(encode(m)) for m in batch)`` of :class:`Counts` messages, without
    encoding them one by one: their integers' digits are counted (compiled, in one call)
    and their floats encoded in one list."""
    if not batch:
        return 0
    epochs, agents, steps, row_lists, pair_lists, sums = zip(*map(_COUNTS_FIELDS, batch),
                                                              strict=True)
    rows = [_table(r, 4) for r in row_lists]
    pairs = [_table(p, 2) for p in pair_lists]
    heads = np.array((epochs, agents, steps), dtype=np.int64)
    size = len(batch) * _EMPTY_COUNTS + int(_counts_chars(
        heads, np.concatenate(rows, dtype=np.int64), np.fromiter(map(len, rows), np.int64),
        np.concatenate(pairs, dtype=np.int64), np.fromiter(map(len, pairs), np.int64)))
    floats = np.concatenate(sums, dtype=np.float64)
    if len(floats):  # "[x,y,...]" of every float is 1 + (their chars and commas) + 1
        size += len(_encoder.encode(floats.tolist())) - 1 - sum(1 for s in sums if len(s))
    return size


_COUNTS_FIELDS = operator.attrgetter("epoch", "agent", "steps", "transitions", "pairs",
                                     "reward_sums")


class Sparse(Protocol):
    """Sparse samples as :class:`Counts` (and gossip's aggregates) carry them."""

    @property
    def transitions(self) -> Rows: ...
    @property
    def pairs(self) -> Pairs: ...
    @property
    def reward_sums(self) -> Times: ...


def add_counts(message: Sparse, transitions: np.ndarray, reward_sums: np.ndarray) -> None:
    """Add a :class:`Counts` message's samples to dense arrays in place."""
    _add_sparse(*count_arrays(message), transitions, reward_sums)


def count_arrays(message: Sparse) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A :class:`Counts` message's ``[s, a, s_next, count]`` rows, ``[s, a]`` pairs and
    reward sums as arrays (decoded from the wire they are lists)."""
    rows, pairs, sums = message.transitions, message.pairs, message.reward_sums
    if type(rows) is np.ndarray and type(pairs) is np.ndarray and type(sums) is np.ndarray:
        return rows, pairs, sums  # in-process: the kernel's own arrays
    if isinstance(rows, np.ndarray):
        return rows, np.asarray(pairs), np.asarray(sums)
    return (np.asarray(rows, dtype=np.int64).reshape(-1, 4),
            np.asarray(pairs, dtype=np.int64).reshape(-1, 2),
            np.asarray(sums, dtype=np.float64))


@nb.njit(cache=True)
def _add_sparse(rows, pairs, sums, transitions, reward_sums):
    for i in range(rows.shape[0]):
        transitions[rows[i, 0], rows[i, 1], rows[i, 2]] += rows[i, 3]
    for j in range(pairs.shape[0]):
        reward_sums[pairs[j, 0], pairs[j, 1]] += sums[j]
