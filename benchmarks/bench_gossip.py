"""Gossip mode: communication by topology, and regret / rounds against per-hop latency.

    python benchmarks/bench_gossip.py [--seeds 5] [--horizon 100000] [--out benchmarks/figures]

Part 1: messages and bytes per sync round by topology and M (RiverSwim-6, T = 5000,
zero latency, where every topology has the central coordinator's trajectory), with the
central coordinator and the spanning-tree variant alongside.
Part 2: per-agent regret and sync rounds against the per-hop latency h (RiverSwim-6,
M = 8 on a ring), mean ± 95% CI over seeds, and a figure of regret against latency.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

import actorrl
from actorrl.envs import riverswim

TOPOLOGIES = ["complete", "ring", "line", "star", "grid", "erdos-renyi", "random-regular"]


def per_round(res) -> tuple[float, float]:
    rounds = res.sync_rounds - 1
    return res.total_messages / rounds, res.total_bytes / rounds


def communication_table(mdp, horizon: float) -> None:
    print(f"Messages and bytes per sync round (RiverSwim-6, T = {horizon:g}, seed 0)")
    print(f"{'mode':<28} {'M':>3} {'rounds':>7} {'messages/round':>15} {'bytes/round':>12}")
    for agents in (4, 8, 16):
        runs = {"central coordinator": {"mode": "central"}}
        for name in TOPOLOGIES:
            runs[f"gossip {name}"] = {"mode": "gossip", "topology": name}
        runs["gossip spanning tree"] = {"mode": "gossip", "topology": "complete",
                                        "broadcast": "spanning-tree"}
        for label, extra in runs.items():
            res = actorrl.simulate(mdp, agents=agents, horizon=horizon, seed=0,
                                   engine="actors", **extra)
            messages, size = per_round(res)
            print(f"{label:<28} {agents:>3} {res.sync_rounds:>7} {messages:>15.1f} "
                  f"{size:>12.0f}")


def latency_study(mdp, horizon: float, seeds: int, out: Path) -> None:
    hops = [0.0, 1.0, 10.0, 100.0]
    print(f"\nPer-hop latency h (RiverSwim-6, M = 8, ring, T = {horizon:g}, {seeds} seeds)")
    print(f"{'h':>6} {'regret per agent':>20} {'sync rounds':>16} {'round latency':>14}")
    means, halves = [], []
    for h in hops:
        regret, rounds, latency = [], [], []
        for seed in range(seeds):
            res = actorrl.simulate(mdp, agents=8, horizon=horizon, seed=seed, engine="actors",
                                   mode="gossip", topology="ring", latency=h)
            regret.append(res.average_regret[-1])
            rounds.append(res.sync_rounds)
            latency.append(res.details["round_latency"].mean())
        r = np.array(regret)
        half = 1.96 * r.std(ddof=1) / np.sqrt(len(r)) if len(r) > 1 else 0.0
        means.append(r.mean())
        halves.append(half)
        print(f"{h:>6g} {r.mean():>12.1f} ± {half:>6.1f} {np.mean(rounds):>16.1f} "
              f"{np.mean(latency):>14.1f}")
    fig = Figure(figsize=(5, 3.5))
    ax = fig.subplots()
    x = np.arange(len(hops))
    ax.errorbar(x, means, yerr=halves, marker="o", capsize=3)
    ax.set_xticks(x, [f"{h:g}" for h in hops])
    ax.set_xlabel("per-hop latency h (simulated time)")
    ax.set_ylabel("per-agent regret at T")
    ax.set_title("Gossip dist-UCRL, ring of 8, RiverSwim-6")
    fig.tight_layout()
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / "gossip_latency.png", dpi=120)
    print(f"figure: {out / 'gossip_latency.png'}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--horizon", type=float, default=100_000)
    parser.add_argument("--out", type=Path, default=Path("benchmarks/figures"))
    args = parser.parse_args()
    mdp = riverswim(6)
    communication_table(mdp, 5_000)
    latency_study(mdp, args.horizon, args.seeds, args.out)


if __name__ == "__main__":
    main()
