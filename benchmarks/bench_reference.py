"""Reference-engine throughput and EVI cost per iteration.

    python benchmarks/bench_reference.py [--repeat 3]

Prints agent-steps/s of the compiled lock-step engine on RiverSwim-6 (T = 1e5,
M in {1, 4, 16}) for dist-UCRL and mod-UCRL2 (and UCRL2, M = 1), and the time of one
EVI iteration for S in {6, 20, 100, 500} (A = 6), each the best of ``--repeat`` runs
after a warm-up.
"""

from __future__ import annotations

import argparse

import numpy as np
from timing import best_time

import actorrl
from actorrl.envs import riverswim
from actorrl.learn.bounds import confidence_bounds
from actorrl.learn.evi import extended_value_iteration


def engine_rows(repeat: int, horizon: int) -> list[tuple[str, int, float, float, int]]:
    mdp = riverswim(6)
    rows = []
    runs = [("ucrl2", 1)] + [(algorithm, agents) for algorithm in ("dist-ucrl", "mod-ucrl2")
                             for agents in (1, 4, 16)]
    for algorithm, agents in runs:
        def run(algorithm=algorithm, agents=agents):
            return actorrl.simulate(mdp, algorithm=algorithm, agents=agents, horizon=horizon,
                                    seed=0)
        seconds = best_time(run, repeat)[0]
        rows.append((algorithm, agents, seconds, agents * horizon / seconds,
                     run().sync_rounds))
    return rows


def evi_rows(repeat: int, n_actions: int = 6, iterations: int = 50) -> list[tuple[int, float]]:
    rng = np.random.default_rng(0)
    rows = []
    for n_states in (6, 20, 100, 500):
        # dense rows with many samples: every ball narrower than the simplex (the worst case)
        counts = 1000 * rng.integers(0, 5, size=(n_states, n_actions, n_states))
        rewards = rng.uniform(size=(n_states, n_actions)) * counts.sum(axis=2)
        p_hat, r_tilde, d, _ = confidence_bounds(counts, rewards, 4, float(counts.sum()))

        def run(p_hat=p_hat, d=d, r_tilde=r_tilde):
            # eps = 0 never converges: exactly `iterations` iterations run.
            return extended_value_iteration(p_hat, d, r_tilde, 0.0, iterations)

        rows.append((n_states, best_time(run, repeat)[0] / iterations))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--horizon", type=int, default=100_000)
    args = parser.parse_args()
    print(f"Reference engine, RiverSwim-6, T = {args.horizon}, best of {args.repeat}")
    print(f"{'algorithm':<10} {'M':>3} {'seconds':>8} {'agent-steps/s':>14} {'rounds':>7}")
    for algorithm, agents, seconds, rate, rounds in engine_rows(args.repeat, args.horizon):
        print(f"{algorithm:<10} {agents:>3} {seconds:>8.3f} {rate / 1e6:>12.1f} M {rounds:>7}")
    print("\nEVI, A = 6, time per iteration")
    for n_states, seconds in evi_rows(args.repeat):
        print(f"S = {n_states:>4}: {seconds * 1e3:8.3f} ms")


if __name__ == "__main__":
    main()
