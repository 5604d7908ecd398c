"""Timing helpers shared by the benchmarks."""

from __future__ import annotations

import argparse
import time


def best_of_interleaved(runs: dict, repeat: int) -> dict:
    """Best time of each run over ``repeat`` rounds that alternate the runs (so that a
    slow moment of the machine hits all of them alike), after a warm-up of each;
    ``{name: (seconds, last result)}``."""
    results = {name: fn() for name, fn in runs.items()}
    seconds: dict = {name: [] for name in runs}
    for _ in range(repeat):
        for name, fn in runs.items():
            start = time.perf_counter()
            results[name] = fn()
            seconds[name].append(time.perf_counter() - start)
    return {name: (min(seconds[name]), results[name]) for name in runs}


def best_time(fn, repeat: int) -> tuple[float, object]:
    """Best time of ``fn`` over ``repeat`` calls after a warm-up, and its last result."""
    return best_of_interleaved({"run": fn}, repeat)["run"]


def riverswim_options(description: str, repeat: int = 10) -> tuple[argparse.Namespace, dict]:
    """The arguments of a RiverSwim-6 benchmark (``--repeat``, ``--horizon``, ``--agents``)
    and ``simulate``'s keywords for them (seed 0)."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--repeat", type=int, default=repeat)
    parser.add_argument("--horizon", type=float, default=100_000)
    parser.add_argument("--agents", type=int, default=16)
    args = parser.parse_args()
    return args, {"agents": args.agents, "horizon": args.horizon, "seed": 0}
