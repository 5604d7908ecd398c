"""Actor runtime against the reference engine, side by side in one run.

    python benchmarks/bench_actors.py [--repeat 10] [--horizon 100000] [--agents 16]

Prints agent-steps/s of both engines on RiverSwim-6 with equal speeds (and their
ratio), the cost of a heterogeneous fleet (lognormal durations, sigma 0.5) relative to
the equal-speed actor run and to a fleet of constant speeds 0.5, 0.6, ..., 2.0 (exact
time: steps tie only where their rational completion times are equal), and the fraction
of wasted (cut-back) steps.
"""

from __future__ import annotations

from timing import best_of_interleaved, riverswim_options

import actorrl
from actorrl.envs import riverswim


def main() -> None:
    args, common = riverswim_options(__doc__.splitlines()[0])
    mdp = riverswim(6)
    mixed = [round(0.5 + 1.5 * i / max(1, args.agents - 1), 1) for i in range(args.agents)]
    runs = {
        "reference": lambda: actorrl.simulate(mdp, engine="reference", **common),
        "actors": lambda: actorrl.simulate(mdp, engine="actors", **common),
        "actors, lognormal 0.5": lambda: actorrl.simulate(
            mdp, engine="actors", speeds=actorrl.durations.lognormal(0.5), **common
        ),
        # constant speeds with one decimal: nothing random, few ties
        "actors, speeds 0.5..2": lambda: actorrl.simulate(
            mdp, engine="actors", speeds=mixed, **common
        ),
    }
    print(f"RiverSwim-6, dist-UCRL, M = {args.agents}, T = {args.horizon:g}, "
          f"best of {args.repeat}")
    print(f"{'run':<24} {'seconds':>8} {'agent-steps/s':>14} {'rounds':>7} {'ms/round':>9} "
          f"{'wasted':>8}")
    figures = {}
    for name, (seconds, res) in best_of_interleaved(runs, args.repeat).items():
        steps = int(res.steps.sum())
        figures[name] = seconds
        wasted = res.wasted_steps / steps
        print(f"{name:<24} {seconds:>8.3f} {steps / seconds / 1e6:>12.2f} M "
              f"{res.sync_rounds:>7} {seconds / res.sync_rounds * 1e3:>9.3f} {wasted:>8.2%}")
    print(f"\nactors / reference throughput: {figures['reference'] / figures['actors']:.2f}x "
          "(target >= 0.5)")
    print(f"heterogeneous / equal-speed actor time: "
          f"{figures['actors, lognormal 0.5'] / figures['actors']:.2f}x (target <= 1.5)")
    print(f"heterogeneous / constant speeds 0.5..2: "
          f"{figures['actors, lognormal 0.5'] / figures['actors, speeds 0.5..2']:.2f}x")


if __name__ == "__main__":
    main()
