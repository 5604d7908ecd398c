"""The sparse Bernstein box computes exactly what the dense one computes."""

from __future__ import annotations

import numpy as np
from counts_support import pooled_counts
from hypothesis import given, settings

from actorrl.envs import garnet
from actorrl.learn import bernstein
from actorrl.learn.evi import BOX, optimistic_iteration
from actorrl.learn.sparse import support
from actorrl.learn.sparse_box import sparse_box_iteration


@settings(max_examples=150, deadline=None)
@given(pooled_counts())
def test_sparse_bernstein_bounds_and_box_evi_equal_the_dense_ones_bit_for_bit(case):
    counts, sums, agents, total = case
    delta = 0.05
    lower, upper, r_tilde, eps = bernstein.bernstein_bounds(counts, sums, agents, total, delta)
    indptr, next_states, nz = support(counts)
    lower_nz, upper_nz, upper0, r_tilde_s, eps_s = bernstein.sparse_bernstein_bounds(
        indptr, nz, sums, agents, total, delta)
    s, a, s2 = np.nonzero(counts)
    np.testing.assert_array_equal(lower_nz, lower[s, a, s2])
    np.testing.assert_array_equal(upper_nz, upper[s, a, s2])
    unvisited = counts == 0
    np.testing.assert_array_equal(  # every unvisited next state: [0, upper0(s, a)]
        np.broadcast_to(upper0[:, :, None], counts.shape)[unvisited], upper[unvisited])
    assert not lower[unvisited].any()
    np.testing.assert_array_equal(r_tilde_s, r_tilde)
    assert eps_s == eps
    dense = optimistic_iteration(BOX, lower, np.empty((0, 0)), lower, upper, r_tilde, eps,
                                 100_000)
    sparse = sparse_box_iteration(indptr, next_states, lower_nz, upper_nz, upper0, r_tilde,
                                  eps, 100_000)
    np.testing.assert_array_equal(sparse[0], dense[0])
    assert sparse[1] == dense[1]
    np.testing.assert_array_equal(sparse[2], dense[2])
    learner = bernstein.sparse_synchronize(indptr, next_states, nz, sums, agents, total,
                                           100_000, delta)
    np.testing.assert_array_equal(learner[0], dense[0])
    assert learner[1] == dense[1]


def test_the_iteration_cap_is_reported_the_same_way():
    mdp = garnet(12, 3, 2, seed=4)
    counts = (mdp.transitions > 0).astype(np.int64) * 10_000
    sums = counts.sum(axis=2) * mdp.rewards
    total = float(counts.sum())
    dense = bernstein.synchronize(counts, sums, 2, total, 1, 0.05)
    sparse = bernstein.sparse_synchronize(*support(counts), sums, 2, total, 1, 0.05)
    np.testing.assert_array_equal(sparse[0], dense[0])
    assert sparse[1] == dense[1] == -1


def test_a_pair_without_samples_may_put_all_its_mass_anywhere():
    """No sample: every next state in [0, 1], so the optimistic law sits on the best."""
    counts = np.zeros((3, 1, 3), dtype=np.int64)
    counts[0, 0, 1] = counts[1, 0, 2] = 0
    sums = np.zeros((3, 1))
    lower_nz, upper_nz, upper0, r_tilde, _ = bernstein.sparse_bernstein_bounds(
        *support(counts)[::2], sums, 1, 0.0, 0.05)
    assert lower_nz.size == upper_nz.size == 0
    np.testing.assert_array_equal(upper0, np.ones((3, 1)))
    np.testing.assert_array_equal(r_tilde, np.ones((3, 1)))
