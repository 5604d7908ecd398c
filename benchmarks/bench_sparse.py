"""Dense against sparse SYNCHRONIZE (the paper's L1 set, Bernstein's box, KL), over S.

    python benchmarks/bench_sparse.py [--repeat 5] [--sizes 20 100 500 2000]

For garnet(S, 4, 3) (three next states per pair) with pooled counts of ``--samples``
per pair drawn from its laws (so about 3 non-zeros per row), M = 16: the time of one
synchronisation (confidence bounds + EVI to convergence) on the dense path and on the
sparse path, their EVI iteration counts (equal: the two compute the same thing bit for
bit), the sparse path's parts (listing the non-zeros of the dense counts, and one EVI
iteration, whose cost should grow as S log S + nnz) and the ratio. Best of ``repeat``
after a warm-up. Two more tables do the same for the ``bernstein`` and ``kl`` learners
(their sparse paths timed from the listed non-zeros, as the engines' pooled counts hand
them over).
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from timing import best_time

from actorrl.envs import garnet
from actorrl.learn import bernstein, klucrl
from actorrl.learn.sparse import (
    sparse_confidence_bounds,
    sparse_extended_value_iteration,
    sparse_synchronize,
    support,
)
from actorrl.learn.synchronize import synchronize


def pooled(n_states: int, per_pair: int, seed: int = 0):
    mdp = garnet(n_states, 4, 3, seed=seed)
    rng = np.random.default_rng(seed)
    counts = np.zeros(mdp.transitions.shape, dtype=np.int64)
    for s in range(n_states):
        for a in range(4):
            counts[s, a] = rng.multinomial(per_pair, mdp.transitions[s, a])
    sums = rng.binomial(counts.sum(axis=2), mdp.rewards).astype(np.float64)
    return counts, sums


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--sizes", type=int, nargs="+", default=[20, 100, 500, 2000])
    parser.add_argument("--samples", type=int, default=1000)
    args = parser.parse_args()
    print(f"garnet(S, 4, 3), {args.samples} samples per pair, M = 16, best of {args.repeat}")
    print(f"{'S':>6} {'nnz':>7} {'iters':>6} {'dense ms':>9} {'sparse ms':>10} "
          f"{'dense/sparse':>12} {'listing ms':>11} {'us/iter':>8} "
          f"{'ns/iter per (S log S + nnz)':>28}")
    for n_states in args.sizes:
        counts, sums = pooled(n_states, args.samples)
        total = float(counts.sum())
        dense_s, (dense_policy, dense_it) = best_time(
            lambda c=counts, r=sums, t=total: synchronize(c, r, 16, t, 100_000), args.repeat)
        sparse_s, (sparse_policy, sparse_it) = best_time(
            lambda c=counts, r=sums, t=total: sparse_synchronize(c, r, 16, t, 100_000),
            args.repeat)
        assert sparse_it == dense_it and np.array_equal(sparse_policy, dense_policy)
        listing_s, (indptr, next_states, nz) = best_time(lambda c=counts: support(c),
                                                         args.repeat)
        model = (indptr, next_states,
                 *sparse_confidence_bounds(indptr, nz, sums, 16, total)[:3])
        eps = 1.0 / math.sqrt(total)
        evi_s, (_, evi_it, _) = best_time(
            lambda m=model, e=eps: sparse_extended_value_iteration(*m[:3], m[4], m[3], e,
                                                                   100_000), args.repeat)
        nnz = int(np.count_nonzero(counts))
        per_iter = evi_s / abs(evi_it) * 1e6
        work = n_states * math.log2(n_states) + nnz
        print(f"{n_states:>6} {nnz:>7} {dense_it:>6} {dense_s * 1e3:>9.2f} "
              f"{sparse_s * 1e3:>10.2f} {dense_s / sparse_s:>11.1f}x "
              f"{listing_s * 1e3:>11.2f} {per_iter:>8.1f} {per_iter / work * 1e3:>28.1f}")
    for name, module in (("bernstein", bernstein), ("kl", klucrl)):
        learner_table(name, module, args)


def learner_table(name: str, module, args) -> None:
    """Dense against sparse SYNCHRONIZE of a learner with parameter ``delta``; its sparse
    path timed from the listed non-zeros (as the engines' pooled counts hand them over)."""
    print()
    print(f"{name} (delta = 0.05), same counts, best of {args.repeat}")
    print(f"{'S':>6} {'nnz':>7} {'iters':>6} {'dense ms':>9} {'sparse ms':>10} "
          f"{'dense/sparse':>12} {'us/iter':>8} {'ns/iter per (S log S + nnz)':>28}")
    for n_states in args.sizes:
        counts, sums = pooled(n_states, args.samples)
        total = float(counts.sum())
        listed = support(counts)
        dense_s, (dense_policy, dense_it) = best_time(
            lambda c=counts, r=sums, t=total: module.synchronize(c, r, 16, t, 100_000, 0.05),
            args.repeat)
        sparse_s, (sparse_policy, sparse_it) = best_time(
            lambda m=listed, r=sums, t=total: module.sparse_synchronize(
                *m, r, 16, t, 100_000, 0.05), args.repeat)
        assert sparse_it == dense_it and np.array_equal(sparse_policy, dense_policy)
        nnz = int(np.count_nonzero(counts))
        per_iter = sparse_s / abs(sparse_it) * 1e6
        work = n_states * math.log2(n_states) + nnz
        print(f"{n_states:>6} {nnz:>7} {dense_it:>6} {dense_s * 1e3:>9.2f} "
              f"{sparse_s * 1e3:>10.2f} {dense_s / sparse_s:>11.1f}x "
              f"{per_iter:>8.1f} {per_iter / work * 1e3:>28.1f}")

if __name__ == "__main__":
    main()
