"""``optimal_gain`` on Taxi, on a quiet machine and under a parallel CPU load, side by side.

    python benchmarks/bench_solve.py [--repeat 5] [--load 2]

Taxi is Gymnasium's ``Taxi-v4`` (``from_gymnasium(..., prune_unreachable=True,
reward_range="auto")``: 400 states, 6 actions). The figures are the best time of
``repeat`` solves (the solution cache emptied before each) with the project's default of
one BLAS thread and with the library's own thread count (``ACTORRL_BLAS_THREADS=all``),
first on the machine as it is, then while ``--load`` processes spin on the CPU.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import time


def spin(stop) -> None:
    """Keep one core busy until ``stop`` is set."""
    x = 0
    while not stop.is_set():
        for _ in range(100_000):
            x += 1


def best_solve(mdp, repeat: int, threads: str) -> float:
    from actorrl import solve
    from actorrl.blas import VARIABLE

    os.environ[VARIABLE] = threads
    best = float("inf")
    for _ in range(repeat):
        solve._SOLVED.clear()
        start = time.perf_counter()
        solve.optimal_gain(mdp)
        best = min(best, time.perf_counter() - start)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--load", type=int, default=2)
    args = parser.parse_args()
    import gymnasium as gym

    from actorrl.envs import from_gymnasium

    mdp = from_gymnasium(gym.make("Taxi-v4"), prune_unreachable=True, reward_range="auto")
    best_solve(mdp, 1, "1")  # warm-up
    quiet = {t: best_solve(mdp, args.repeat, t) for t in ("1", "all")}
    stop = multiprocessing.Event()
    workers = [multiprocessing.Process(target=spin, args=(stop,)) for _ in range(args.load)]
    for w in workers:
        w.start()
    try:
        time.sleep(0.5)
        loaded = {t: best_solve(mdp, args.repeat, t) for t in ("1", "all")}
    finally:
        stop.set()
        for w in workers:
            w.join()
    print(f"optimal_gain(Taxi), best of {args.repeat}; load = {args.load} spinning processes")
    print(f"{'BLAS threads':<14} {'quiet s':>8} {'loaded s':>9} {'loaded/quiet':>13}")
    for t, label in (("1", "1 (default)"), ("all", "library's")):
        print(f"{label:<14} {quiet[t]:>8.3f} {loaded[t]:>9.3f} {loaded[t] / quiet[t]:>12.2f}x")


if __name__ == "__main__":
    main()
