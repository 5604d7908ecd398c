"""How linear is the per-agent regret at T = 1e5 on the paper's environments?

    python benchmarks/paper_linearity.py [--seeds 10]

For dist-UCRL at M = 1, 4, 16 (reference engine), the mean per-agent regret at T/2 and
T and the ratio of the second half's added regret to the first half's (1: linear).
"""

from __future__ import annotations

import argparse

import numpy as np

import actorrl
from actorrl.envs import gridworld, riverswim


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    args = parser.parse_args()
    envs = {"riverswim6": riverswim(6), "riverswim12": riverswim(12), "gridworld": gridworld()}
    for name, mdp in envs.items():
        for agents in (1, 4, 16):
            runs = [actorrl.simulate(mdp, agents=agents, horizon=100_000, seed=s)
                    for s in range(args.seeds)]
            curve = np.mean([r.average_regret for r in runs], axis=0)
            half = curve[np.searchsorted(runs[0].checkpoints, 50_000)]
            full = curve[-1]
            print(f"{name:12s} M={agents:2d} R(T/2)={half:9.1f} R(T)={full:9.1f} "
                  f"second-half/first-half={(full - half) / half:.2f}")


if __name__ == "__main__":
    main()
