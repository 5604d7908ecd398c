"""The compiled lengths of encodings: equal to the encoder's, or declined."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

from actorrl.kernels import digits
from actorrl.runtime import messages as msg

INDEX = st.integers(0, msg.MAX_INT)
# integral floats (exact: counted), other floats (declined), and the edges of both
SUM = st.one_of(st.integers(0, 2**53 - 1).map(float),
                st.floats(0.0, 1e300, allow_nan=False, allow_infinity=False),
                st.sampled_from([0.0, -0.0, 1.0, 2.0**53, 2.0**53 - 1, 1e16, 0.5, 5e-324]))


@settings(max_examples=300, deadline=None)
@given(epoch=INDEX, agent=INDEX, steps=INDEX,
       rows=st.lists(st.tuples(INDEX, INDEX, INDEX, st.integers(1, msg.MAX_INT)),
                     max_size=6),
       pairs=st.lists(st.tuples(INDEX, INDEX), max_size=4), sums=st.lists(SUM, max_size=4))
@example(epoch=0, agent=0, steps=0, rows=[], pairs=[], sums=[])
@example(epoch=3, agent=1, steps=2, rows=[], pairs=[(0, 0)], sums=[-0.0])
def test_counts_chars_gives_the_encoded_length_or_declines(epoch, agent, steps, rows, pairs,
                                                           sums):
    counts = msg.Counts(epoch, agent, steps, np.array(rows, dtype=np.int64).reshape(-1, 4),
                        np.array(pairs, dtype=np.int64).reshape(-1, 2),
                        np.array(sums, dtype=np.float64))
    chars = digits.counts_chars(agent, steps, counts.transitions, counts.pairs,
                                counts.reward_sums)
    countable = all(s < 2.0**53 and s == int(s) and math.copysign(1.0, s) > 0 for s in sums)
    assert (chars >= 0) == countable
    if countable:
        assert msg.counts_size(counts, chars) == len(msg.encode(counts))
    else:
        assert msg.counts_size(counts, chars) is None
