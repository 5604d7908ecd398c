"""An agent's upload from its counts kept by position equals the dense scan's."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from actorrl.envs import garnet, gridworld, riverswim
from actorrl.kernels.chunk import new_touched, take_positions, take_sparse, take_touched
from actorrl.kernels.step import step_table


@settings(max_examples=60, deadline=None)
@given(mdp=st.sampled_from([riverswim(6), gridworld(), garnet(9, 3, 4, seed=1),
                            garnet(5, 2, 5, seed=2)]),
       seed=st.integers(0, 2**32 - 1), density=st.floats(0.0, 1.0))
def test_take_positions_equals_take_sparse_of_the_dense_counts(mdp, seed, density):
    rng = np.random.default_rng(seed)
    offsets, next_states, _ = step_table(mdp.transitions)
    positional = np.where(rng.random(next_states.shape) < density,
                          rng.integers(1, 50, next_states.shape), 0)
    dense = np.zeros(mdp.transitions.shape, dtype=np.int64)
    pair = np.repeat(np.arange(len(offsets) - 1), np.diff(offsets))
    s, a = np.divmod(pair, mdp.n_actions)
    dense[s, a, next_states] = positional
    sums = np.round(rng.random(dense.shape[:2]) * dense.sum(axis=2), 3)
    sums_dense = sums.copy()
    got = take_positions(offsets, next_states, positional, sums)
    want = take_sparse(dense, sums_dense)
    for g, w in zip(got, want, strict=True):
        np.testing.assert_array_equal(g, w)
    assert not positional.any() and not sums.any()  # taken: cleared


@settings(max_examples=60, deadline=None)
@given(mdp=st.sampled_from([riverswim(6), gridworld(), garnet(9, 3, 4, seed=1),
                            garnet(5, 2, 5, seed=2)]),
       seed=st.integers(0, 2**32 - 1), density=st.floats(0.0, 1.0),
       undone=st.floats(0.0, 1.0))
def test_take_touched_equals_take_positions(mdp, seed, density, undone):
    """Over the listed entries only (in first-sample order, some back at zero after a
    cut-back), the same upload as the full scan, and everything cleared."""
    rng = np.random.default_rng(seed)
    offsets, next_states, _ = step_table(mdp.transitions)
    entries = next_states.shape[0]
    listed = np.flatnonzero(rng.random(entries) < density)
    rng.shuffle(listed)
    counts = np.zeros(entries, dtype=np.int64)
    counts[listed] = np.where(rng.random(len(listed)) < undone, 0,
                              rng.integers(1, 50, len(listed)))
    pair = np.repeat(np.arange(len(offsets) - 1), np.diff(offsets))
    sums = np.zeros((mdp.n_states, mdp.n_actions))
    s, a = np.divmod(pair[listed], mdp.n_actions)
    sums[s, a] = np.round(rng.random(len(listed)) * 7, 3)  # an undone pair may keep a residue
    touched = new_touched(entries)
    touched[0] = len(listed)
    touched[1:len(listed) + 1] = listed
    touched[entries + 1 + listed] = pair[listed] + 1  # as run_chunk lists them
    counts_copy, sums_copy = counts.copy(), sums.copy()
    got = take_touched(next_states, counts, sums, touched)
    want = take_positions(offsets, next_states, counts_copy, sums_copy)
    for g, w in zip(got, want, strict=True):
        np.testing.assert_array_equal(g, w)
    assert not counts.any() and not sums.any()
    assert touched[0] == 0 and not touched[entries + 1:].any()  # the list is empty
