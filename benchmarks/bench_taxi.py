"""Taxi (400 states) with dist-UCRL: both engines side by side, time per sync and memory.

    python benchmarks/bench_taxi.py [--repeat 3] [--horizon 100000] [--agents 16]
                                    [--learner paper] [--engines reference actors]

Taxi is Gymnasium's ``Taxi-v4`` through ``from_gymnasium(..., prune_unreachable=True,
reward_range="auto")``: 400 states, 6 actions. Each engine runs in its own process (so
that its peak resident memory is its own), ``repeat`` times after a warm-up run; the
figures are the best wall time, the number of syncs, the mean time of a sync (the
learner's ``synchronize``) over the run and over its last 1,000 syncs, and the process's
peak resident memory. ``--learner`` names the learner (the paper's by default).
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time


def measure(engine: str, horizon: float, agents: int, repeat: int, learner_name: str
            ) -> dict:
    """One engine's figures (run in this process)."""
    import gymnasium as gym
    import numpy as np

    import actorrl
    from actorrl.envs import from_gymnasium
    from actorrl.learn import registry

    mdp = from_gymnasium(gym.make("Taxi-v4"), prune_unreachable=True, reward_range="auto")
    learner = registry.get(learner_name)
    original = learner.synchronize
    sync_seconds: list[float] = []

    def timed(pooled):
        start = time.perf_counter()
        out = original(pooled)
        sync_seconds.append(time.perf_counter() - start)
        return out

    object.__setattr__(learner, "synchronize", timed)  # a frozen dataclass
    run = {"agents": agents, "seed": 0, "engine": engine, "learner": learner_name}
    actorrl.simulate(mdp, horizon=2_000, **run)  # warm-up
    best = None
    for _ in range(repeat):
        sync_seconds.clear()
        start = time.perf_counter()
        res = actorrl.simulate(mdp, horizon=horizon, **run)
        wall = time.perf_counter() - start
        syncs = np.array(sync_seconds)
        if best is None or wall < best["wall"]:
            best = {"wall": wall, "syncs": res.sync_rounds, "sync_ms": 1e3 * syncs.mean(),
                    "late_ms": 1e3 * syncs[-1000:].mean(), "steps": int(res.steps.sum())}
    best["peak_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--horizon", type=float, default=100_000)
    parser.add_argument("--agents", type=int, default=16)
    parser.add_argument("--learner", default="paper")
    parser.add_argument("--engines", nargs="+", default=["reference", "actors"],
                        choices=["reference", "actors"])
    parser.add_argument("--engine", help=argparse.SUPPRESS)  # the child process's part
    args = parser.parse_args()
    if args.engine:
        print(json.dumps(measure(args.engine, args.horizon, args.agents, args.repeat,
                                 args.learner)))
        return
    print(f"Taxi (400 states, 6 actions), dist-UCRL, learner {args.learner}, M = {args.agents}, "
          f"T = {args.horizon:g}, best of {args.repeat}")
    print(f"{'engine':<10} {'seconds':>8} {'syncs':>6} {'ms/sync':>8} {'late ms/sync':>13} "
          f"{'agent-steps/s':>14} {'peak MiB':>9}")
    for engine in args.engines:
        out = subprocess.run([sys.executable, __file__, "--engine", engine, "--horizon",
                              str(args.horizon), "--agents", str(args.agents), "--repeat",
                              str(args.repeat), "--learner", args.learner],
                             check=True, capture_output=True, text=True)
        f = json.loads(out.stdout.strip().splitlines()[-1])
        print(f"{engine:<10} {f['wall']:>8.2f} {f['syncs']:>6} {f['sync_ms']:>8.3f} "
              f"{f['late_ms']:>13.3f} {f['steps'] / f['wall'] / 1e6:>12.2f} M "
              f"{f['peak_mib']:>9.0f}")


if __name__ == "__main__":
    main()
