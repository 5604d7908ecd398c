"""Ablation: the paper's dist-UCRL trigger against the speed-aware trigger on a
heterogeneous fleet.

    python benchmarks/ablation_speed_aware.py [--seeds 10] [--horizon 100000]

Fleet: 8 agents with speeds 0.25, 0.5, 1, 1, 1, 2, 4, 4 (constant durations) and the
same fleet with lognormal durations (sigma 0.5), on RiverSwim-6. Prints, per rule, the
mean over seeds (± 95% normal CI) of the fleet's regret per agent-step at the horizon,
of the sync rounds, and each speed class's share of the sync requests.
"""

from __future__ import annotations

import argparse

import numpy as np

import actorrl
from actorrl.envs import riverswim

SPEEDS = [0.25, 0.5, 1.0, 1.0, 1.0, 2.0, 4.0, 4.0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--horizon", type=float, default=100_000)
    args = parser.parse_args()
    mdp = riverswim(6)
    fleets = {"constant": SPEEDS, "lognormal 0.5": actorrl.durations.lognormal(0.5, SPEEDS)}
    print(f"RiverSwim-6, M = {len(SPEEDS)}, speeds {SPEEDS}, T = {args.horizon:g}, "
          f"{args.seeds} seeds")
    print(f"{'durations':<14} {'trigger':<12} {'regret/step':>16} {'rounds':>14} "
          f"{'requests by speed 0.25/0.5/1/2/4':>34}")
    for fleet, speeds in fleets.items():
        for trigger in ("paper", "speed-aware"):
            per_step, rounds, requests = [], [], []
            for seed in range(args.seeds):
                res = actorrl.simulate(mdp, agents=len(SPEEDS), horizon=args.horizon, seed=seed,
                                       engine="actors", speeds=speeds, trigger=trigger)
                per_step.append(res.regret[:, -1].sum() / res.steps.sum())
                rounds.append(res.sync_rounds)
                requests.append(res.triggers / max(1, res.triggers.sum()))
            share = np.mean(requests, axis=0)
            by_speed = [share[np.array(SPEEDS) == v].sum() for v in sorted(set(SPEEDS))]
            print(f"{fleet:<14} {trigger:<12} {_ci(per_step, '.4f'):>16} "
                  f"{_ci(rounds, '.1f'):>14} {' / '.join(f'{x:.2f}' for x in by_speed):>34}")


def _ci(values: list[float], fmt: str) -> str:
    v = np.asarray(values, dtype=float)
    half = 1.96 * v.std(ddof=1) / np.sqrt(len(v)) if len(v) > 1 else float("nan")
    return f"{v.mean():{fmt}} ± {half:{fmt}}"


if __name__ == "__main__":
    main()
