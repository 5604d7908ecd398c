"""Two versions of the code side by side: the same run in both at once, one per core.

    python benchmarks/compare_commits.py BASE [--work COMMIT] [--agents 16]
        [--horizon 100000] [--repeat 15] [--pairs 4] [--engines reference actors]

A machine whose speed drifts from one minute to the next (a shared or virtual one) makes
two benchmarks run one after the other compare the machine's moments as much as the
code. This script checks out ``BASE`` (and ``--work``, by default the working tree as it
is, uncommitted changes included) as git worktrees and runs the same RiverSwim-6 job in
both at the same time, each process pinned to a core of its own, ``--pairs`` times,
swapping the cores every time. Each process reports the best of ``--repeat`` interleaved
runs of each engine. The script prints every pair, then the median of the pairs' ratios
(work / base, below 1 when the work is faster) and of each side's actors/reference
throughput. Run the same commit on both sides to see the harness's own spread.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _child(args: argparse.Namespace) -> None:
    """One side of a pair: pinned to its core, the best time of each engine."""
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {args.core})
    import actorrl
    from actorrl.envs import riverswim

    mdp = riverswim(6)
    runs = {engine: (lambda engine=engine: actorrl.simulate(
        mdp, engine=engine, agents=args.agents, horizon=args.horizon, seed=0))
        for engine in args.engines}
    for run in runs.values():  # warm-up: compiles or loads the kernels
        run()
    best = dict.fromkeys(runs, float("inf"))
    for _ in range(args.repeat):
        for engine, run in runs.items():
            start = time.perf_counter()
            run()
            best[engine] = min(best[engine], time.perf_counter() - start)
    print(json.dumps(best))


def _git(*args: str) -> str:
    return subprocess.run(["git", "-C", str(ROOT), *args], check=True, capture_output=True,
                          text=True).stdout.strip()


def _side(tree: Path, core: int, args: argparse.Namespace) -> subprocess.Popen:
    command = [sys.executable, str(Path(__file__).resolve()), "--child", "--core", str(core),
               "--agents", str(args.agents), "--horizon", str(args.horizon),
               "--repeat", str(args.repeat), "--engines", *args.engines]
    env = {**os.environ, "PYTHONPATH": str(tree)}
    return subprocess.Popen(command, cwd=tree, env=env, stdout=subprocess.PIPE, text=True)


def _result(process: subprocess.Popen) -> dict[str, float]:
    out, _ = process.communicate()
    if process.returncode:
        raise SystemExit(f"a benchmark process failed (exit {process.returncode})")
    return json.loads(out.splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("base", nargs="?", help="the commit to compare against")
    parser.add_argument("--work", help="the other commit (default: the working tree)")
    parser.add_argument("--agents", type=int, default=16)
    parser.add_argument("--horizon", type=float, default=100_000)
    parser.add_argument("--repeat", type=int, default=15)
    parser.add_argument("--pairs", type=int, default=4)
    parser.add_argument("--engines", nargs="+", default=["reference", "actors"],
                        choices=["reference", "actors"])
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--core", type=int, default=0, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        _child(args)
        return
    if args.base is None:
        parser.error("name the BASE commit to compare against (e.g. HEAD~1)")
    cores = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
    if len(cores) < 2:
        raise SystemExit("this comparison needs two cores: one for each side")
    with tempfile.TemporaryDirectory(prefix="actorrl-compare-") as scratch:
        trees: dict[str, Path] = {}
        try:
            for name, commit in (("base", args.base), ("work", args.work)):
                if commit is None:
                    trees[name] = ROOT
                    continue
                trees[name] = Path(scratch) / name
                _git("worktree", "add", "--detach", str(trees[name]), _git("rev-parse", commit))
            _compare(trees, cores[:2], args)
        finally:
            for tree in trees.values():
                if tree != ROOT:
                    _git("worktree", "remove", "--force", str(tree))


def _compare(trees: dict[str, Path], cores: list[int], args: argparse.Namespace) -> None:
    label = {"base": args.base, "work": args.work or "working tree"}
    print(f"RiverSwim-6, dist-UCRL, M = {args.agents}, T = {args.horizon:g}, best of "
          f"{args.repeat} per side; base = {label['base']}, work = {label['work']}")
    engines = args.engines
    print(f"{'pair':>4} " + " ".join(f"{side + ' ' + e:>16}" for side in trees for e in engines)
          + " " + " ".join(f"{e + ' w/b':>14}" for e in engines))
    ratios: dict[str, list[float]] = {e: [] for e in engines}
    throughput: dict[str, list[float]] = {side: [] for side in trees}
    for pair in range(args.pairs):
        order = cores if pair % 2 == 0 else cores[::-1]
        processes = {side: _side(tree, core, args)
                     for (side, tree), core in zip(trees.items(), order, strict=True)}
        best = {side: _result(process) for side, process in processes.items()}
        for e in engines:
            ratios[e].append(best["work"][e] / best["base"][e])
        if {"reference", "actors"} <= set(engines):
            for side in trees:
                throughput[side].append(best[side]["reference"] / best[side]["actors"])
        print(f"{pair + 1:>4} "
              + " ".join(f"{best[side][e] * 1e3:>13.1f} ms" for side in trees for e in engines)
              + " " + " ".join(f"{ratios[e][-1]:>14.3f}" for e in engines), flush=True)
    print("median work / base: " + ", ".join(
        f"{e} {statistics.median(ratios[e]):.3f}" for e in engines))
    if throughput["base"]:
        print("median actors/reference throughput: " + ", ".join(
            f"{side} {statistics.median(values):.3f}x" for side, values in throughput.items()))


if __name__ == "__main__":
    main()
