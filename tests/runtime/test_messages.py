"""Every message survives its wire encoding; sparse counts round-trip exactly."""

from __future__ import annotations

import msgspec
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from actorrl.kernels.chunk import take_sparse
from actorrl.runtime import messages as msg

EXAMPLES = [
    msg.Policy(3, 12.5, [0, 1, 1], [[0, 2], [1, 0], [5, 7]]),
    msg.SyncRequest(3, 1, 12.5),
    msg.Pause(3, 12.5),
    msg.Counts(3, 1, 4, [(0, 1, 2, 3), (1, 0, 1, 1)], [(0, 1), (1, 0)], [2.0, 0.0]),
    msg.Advance(3, 20.0),
    msg.Advance(3, 20.0, upload=True),
    msg.Progress(3, 1, 19.0, None),
    msg.Progress(3, 1, 19.0, 17.5),
    msg.Finish(30.0, 30.0),
    msg.Report(1, 30, 2, 5, [1.0, 2.5], [0.5, 1.0]),
]


@pytest.mark.parametrize("message", EXAMPLES, ids=lambda m: type(m).__name__)
def test_messages_round_trip(message):
    wire = msg.encode(message)
    assert msg.decode(wire) == message
    assert wire.startswith(b'{"type":"' + type(message).__name__.encode())


def test_numpy_payloads_encode_exactly_like_lists():
    as_lists = msg.Policy(1, 2.0, [0, 1], [[1, 2], [3, 4]])
    as_arrays = msg.Policy(1, 2.0, np.array([0, 1]), np.array([[1, 2], [3, 4]]))
    assert msg.encode(as_arrays) == msg.encode(as_lists)


@pytest.mark.parametrize(
    "wire",
    [b'{"type":"Pause","epoch":"x","until":1.0}', b'{"type":"Nope"}', b"not json",
     b'{"type":"Counts","epoch":1,"agent":0,"steps":1,"transitions":[[1,2]],"pairs":[],'
     b'"reward_sums":[]}'],
)
def test_malformed_messages_are_rejected(wire):
    with pytest.raises(msgspec.DecodeError):
        msg.decode(wire)


@settings(max_examples=100, deadline=None)
@given(arrays(np.int64, (3, 2, 3), elements=st.integers(0, 50)),
       arrays(np.float64, (3, 2), elements=st.floats(0, 100)))
def test_sparse_counts_round_trip_through_the_wire(transitions, reward_sums):
    reward_sums = np.where(transitions.sum(axis=2) > 0, reward_sums, 0.0)
    work_t, work_r = transitions.copy(), reward_sums.copy()
    rows, pairs, sums, total = take_sparse(work_t, work_r)
    assert total == transitions.sum()
    assert not work_t.any() and not work_r.any()  # the agent's delta is reset
    sent = msg.Counts(0, 0, int(transitions.sum()), rows, pairs, sums)
    message = msg.decode(msg.encode(sent))
    got_t, got_r = np.zeros_like(transitions), np.zeros_like(reward_sums)
    msg.add_counts(message, got_t, got_r)
    np.testing.assert_array_equal(got_t, transitions)
    np.testing.assert_array_equal(got_r, reward_sums)


_counts = st.builds(
    lambda head, rows, pairs, sums, as_lists: (
        msg.Counts(*head, rows.tolist(), pairs.tolist(), sums.tolist()) if as_lists
        else msg.Counts(*head, rows, pairs, sums)),
    st.tuples(*[st.integers(0, msg.MAX_INT)] * 3),
    st.integers(0, 4).flatmap(lambda n: arrays(np.int64, (n, 4),
                                               elements=st.integers(1, msg.MAX_INT))),
    st.integers(0, 3).flatmap(lambda n: arrays(np.int64, (n, 2),
                                               elements=st.integers(0, msg.MAX_INT))),
    st.integers(0, 3).flatmap(lambda n: arrays(
        np.float64, n, elements=st.floats(0.0, 1e300, allow_subnormal=True))),
    st.booleans(),
)


@settings(max_examples=200, deadline=None)
@given(batch=st.lists(_counts, max_size=6))
def test_the_counted_size_of_uploads_is_their_encoded_size(batch):
    assert msg.encoded_counts_size(batch) == sum(len(msg.encode(m)) for m in batch)


@settings(max_examples=100, deadline=None)
@given(epoch=st.integers(0, msg.MAX_INT), time=st.floats(0.0, 1e12),
       agents=st.none() | st.integers(0, 10**6),
       tables=st.tuples(st.integers(0, 200), st.integers(1, 6)).flatmap(
           lambda shape: st.tuples(
               arrays(np.int64, shape[0], elements=st.integers(0, shape[1] - 1)),
               arrays(np.int64, shape, elements=st.integers(0, msg.MAX_INT)))))
def test_the_counted_size_of_a_policy_is_its_encoded_size(epoch, time, agents, tables):
    policy, visits = tables
    announcement = msg.Policy(epoch, time, policy, visits, agents)
    assert msg.encoded_size(announcement) == len(msg.encode(announcement))
    for other in EXAMPLES:
        assert msg.encoded_size(other) == len(msg.encode(other))


def test_a_large_policy_is_sized_exactly_without_encoding(monkeypatch):
    rng = np.random.default_rng(5)
    announcement = msg.Policy(41, 1234.5, rng.integers(0, 6, 400),
                              rng.integers(0, 10**9, (400, 6)), 15)
    expected = len(msg.encode(announcement))
    encoded = []
    monkeypatch.setattr(msg, "_encoder", msgspec.json.Encoder(
        enc_hook=lambda obj: encoded.append(obj) or msg.encode_hook(obj)))
    assert msg.encoded_size(announcement) == expected
    assert encoded == []  # no table went through the encoder
