"""The actor runtime's cost per agent and round as the fleet grows, side by side in one run.

    python benchmarks/bench_fleet.py [--repeat 3] [--horizon 20000] [--agents 16 64 256 1024]

RiverSwim-6, dist-UCRL, equal speeds: for each fleet size M, the best wall time of
``repeat`` interleaved runs, the number of sync rounds, microseconds per agent and round
(wall time / (M x rounds)) and its ratio to the smallest fleet's.
"""

from __future__ import annotations

import argparse

from timing import best_of_interleaved

import actorrl
from actorrl.envs import riverswim


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--horizon", type=float, default=20_000)
    parser.add_argument("--agents", type=int, nargs="+", default=[16, 64, 256, 1024])
    args = parser.parse_args()
    mdp = riverswim(6)
    runs = {m: (lambda m=m: actorrl.simulate(mdp, agents=m, horizon=args.horizon, seed=0,
                                              engine="actors"))
            for m in args.agents}
    print(f"Actor runtime, RiverSwim-6, dist-UCRL, T = {args.horizon:g}, best of {args.repeat}")
    print(f"{'M':>6} {'seconds':>8} {'rounds':>7} {'us/agent/round':>15} {'ratio':>6}")
    first = None
    for m, (seconds, res) in best_of_interleaved(runs, args.repeat).items():
        per = seconds / (m * res.sync_rounds) * 1e6
        first = first or per
        print(f"{m:>6} {seconds:>8.2f} {res.sync_rounds:>7} {per:>15.1f} {per / first:>6.2f}")


if __name__ == "__main__":
    main()
