"""The sparse SYNCHRONIZE computes exactly what the dense one computes."""

from __future__ import annotations

import numpy as np
import pytest
from counts_support import pooled_counts
from hypothesis import given, settings

from actorrl.envs import garnet
from actorrl.learn import bernstein, klucrl, union
from actorrl.learn.bounds import confidence_bounds
from actorrl.learn.empirical import empirical_model
from actorrl.learn.evi import KL, extended_value_iteration, kl_iteration, optimistic_iteration
from actorrl.learn.sparse import (
    density,
    sparse_confidence_bounds,
    sparse_empirical_model,
    sparse_extended_value_iteration,
    sparse_synchronize,
    support,
)
from actorrl.learn.synchronize import synchronize


@settings(max_examples=150, deadline=None)
@given(pooled_counts())
def test_sparse_bounds_and_evi_equal_the_dense_ones_bit_for_bit(case):
    counts, sums, agents, total = case
    p_hat, r_tilde, d, eps = confidence_bounds(counts, sums, agents, total)
    indptr, next_states, nz = support(counts)
    p_nz, r_tilde_s, d_s, eps_s = sparse_confidence_bounds(indptr, nz, sums, agents, total)
    s, a, s2 = np.nonzero(counts)
    np.testing.assert_array_equal(next_states, s2)
    np.testing.assert_array_equal(p_nz, p_hat[s, a, s2])
    np.testing.assert_array_equal(r_tilde_s, r_tilde)
    np.testing.assert_array_equal(d_s, d)
    assert eps_s == eps
    dense = extended_value_iteration(p_hat, d, r_tilde, eps, 100_000)
    sparse = sparse_extended_value_iteration(indptr, next_states, p_nz, d, r_tilde, eps,
                                             100_000)
    np.testing.assert_array_equal(sparse[0], dense[0])
    assert sparse[1] == dense[1]
    np.testing.assert_array_equal(sparse[2], dense[2])
    assert sparse_synchronize(counts, sums, agents, total, 100_000)[1] == dense[1]
    assert density(counts) == np.count_nonzero(counts) / counts.size


def test_the_iteration_cap_is_reported_the_same_way():
    mdp = garnet(12, 3, 2, seed=4)
    counts = (mdp.transitions > 0).astype(np.int64) * 3
    sums = counts.sum(axis=2) * mdp.rewards
    dense_policy, dense_iterations = synchronize(counts, sums, 2, float(counts.sum()), 1)
    policy, iterations = sparse_synchronize(counts, sums, 2, float(counts.sum()), 1)
    np.testing.assert_array_equal(policy, dense_policy)
    assert iterations == dense_iterations == -1


@pytest.mark.parametrize(("learner", "module", "name"), [
    ("paper", "builtin", "sparse_synchronize_support"),
    ("union", "union", "sparse_synchronize"),
    ("bernstein", "bernstein", "sparse_synchronize"),
    ("kl", "klucrl", "sparse_synchronize"),
])
def test_the_learners_take_the_sparse_path_where_it_pays_with_the_same_run(
        monkeypatch, learner, module, name):
    import actorrl
    from actorrl.learn import builtin, sparse

    owner = {"builtin": builtin, "union": union, "bernstein": bernstein,
             "klucrl": klucrl}[module]
    mdp = garnet(80, 3, 2, seed=7)
    kwargs = {"agents": 4, "horizon": 3_000, "seed": 1, "learner": learner}
    calls = []
    original = getattr(owner, name)

    def counted(*args):
        calls.append(1)
        return original(*args)

    monkeypatch.setattr(owner, name, counted)
    sparse_run = actorrl.simulate(mdp, **kwargs)
    assert len(calls) == sparse_run.sync_rounds  # every sync went sparse (counts are sparse)
    monkeypatch.setattr(sparse, "SPARSE_MIN_STATES", 10**9)
    dense_run = actorrl.simulate(mdp, **kwargs)
    assert len(calls) == sparse_run.sync_rounds  # ... and none of these
    np.testing.assert_array_equal(sparse_run.policies, dense_run.policies)
    np.testing.assert_array_equal(sparse_run.evi_iterations, dense_run.evi_iterations)
    np.testing.assert_array_equal(sparse_run.regret, dense_run.regret)


@settings(max_examples=80, deadline=None)
@given(pooled_counts())
def test_the_sparse_union_learner_equals_the_dense_one(case):
    """The union-bound set through the sparse path: the same policy and iterations, and
    the sparse empirical model is the dense one's non-zeros."""
    counts, sums, agents, total = case
    indptr, next_states, nz = support(counts)
    p_nz, r_hat, n = sparse_empirical_model(indptr, nz, sums)
    p_hat, r_hat_dense, n_dense = empirical_model(counts, sums)
    s, a, s2 = np.nonzero(counts)
    np.testing.assert_array_equal(p_nz, p_hat[s, a, s2])
    np.testing.assert_array_equal(r_hat, r_hat_dense)
    np.testing.assert_array_equal(n, n_dense)
    dense = union.synchronize(counts, sums, agents, total, 100_000)
    sparse = union.sparse_synchronize(indptr, next_states, nz, sums, agents, total, 100_000)
    np.testing.assert_array_equal(sparse[0], dense[0])
    assert sparse[1] == dense[1]


@settings(max_examples=80, deadline=None)
@given(pooled_counts())
def test_the_sparse_kl_learner_equals_the_dense_one(case):
    """KL-UCRL from the pooled counts' non-zeros: the same policy, iterations and values
    as the dense loop, which lists the supports of ``p_hat`` itself."""
    counts, sums, agents, total = case
    p_hat, r_tilde, radius, eps = klucrl.kl_bounds(counts, sums, agents, total, 0.05)
    none = np.empty((0, 0, 0))
    dense = optimistic_iteration(KL, p_hat, radius, none, none, r_tilde, eps, 100_000)
    indptr, next_states, nz = support(counts)
    p_nz = sparse_empirical_model(indptr, nz, sums)[0]
    sparse = kl_iteration(indptr, next_states, p_nz, radius, r_tilde, eps, 100_000)
    np.testing.assert_array_equal(sparse[0], dense[0])
    assert sparse[1] == dense[1]
    np.testing.assert_array_equal(sparse[2], dense[2])
    learner = klucrl.sparse_synchronize(indptr, next_states, nz, sums, agents, total,
                                        100_000, 0.05)
    np.testing.assert_array_equal(learner[0], dense[0])
    assert learner[1] == dense[1]
