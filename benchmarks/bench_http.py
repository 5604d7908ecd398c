"""The HTTP coordinator over loopback: sync-round latency, bytes per round, requests/s,
and 16 real agent processes against in-process runs.

    python benchmarks/bench_http.py [--horizon 20000] [--seeds 5] [--processes 64]

Part 1 runs a real aiohttp coordinator and M in-process HTTP clients (one asyncio task
each, real sockets) for M = 16 and 64 on RiverSwim-6. A sync round's latency is the wall
time from the coordinator's cut (the pause broadcast) to the next policy broadcast: the
pauses out, every agent's counts in, SYNCHRONIZE + EVI. Part 2 starts `actorrl serve`
and 16 `actorrl agent` processes (T = --horizon) and compares their per-agent regret
with in-process runs of the same settings over --seeds seeds. Part 3 starts `actorrl serve`
and --processes `actorrl agent` processes on one coordinator and reports the round latency
p50/p95 that `/v1/metrics` gives at the end of the run.
"""

from __future__ import annotations

import argparse
import asyncio
import os
import re
import secrets
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import aiohttp
import numpy as np
from aiohttp import web

import actorrl
from actorrl.envs import riverswim
from actorrl.service.remote import run_agent
from actorrl.service.server import CoordinatorService
from actorrl.simulate import plan_run

CLI = str(Path(sys.executable).parent / "actorrl")


async def loopback(agents: int, horizon: float) -> tuple[CoordinatorService, float]:
    plan = plan_run(riverswim(6), agents=agents, horizon=horizon, seed=0)
    token = secrets.token_urlsafe(16)
    service = CoordinatorService(plan, token)
    runner = web.AppRunner(service.app(), access_log=None)
    await runner.setup()
    site = web.TCPSite(runner, "127.0.0.1", 0)
    await site.start()
    url = f"http://127.0.0.1:{site._server.sockets[0].getsockname()[1]}"
    start = time.perf_counter()
    async with aiohttp.ClientSession(connector=aiohttp.TCPConnector(limit=0)) as session:
        await asyncio.gather(*[run_agent(url, token, session=session) for _ in range(agents)])
        await service.done.wait()
    seconds = time.perf_counter() - start
    await runner.cleanup()
    return service, seconds


def part1(horizon: float) -> None:
    print(f"HTTP coordinator on loopback, RiverSwim-6, T = {horizon:g}, in-process clients")
    print(f"{'M':>3} {'rounds':>7} {'p50 ms':>8} {'p95 ms':>8} {'bytes/round':>12} "
          f"{'requests/s':>11} {'wall s':>7}")
    for agents in (16, 64):
        service, seconds = asyncio.run(loopback(agents, horizon))
        res = service.result
        latency = np.array(service.round_seconds) * 1e3
        rounds = res.sync_rounds - 1
        requests = sum(res.messages.values()) + sum(res.control_messages.values())
        print(f"{agents:>3} {res.sync_rounds:>7} {np.percentile(latency, 50):>8.2f} "
              f"{np.percentile(latency, 95):>8.2f} {res.total_bytes / rounds:>12.0f} "
              f"{requests / seconds:>11.0f} {seconds:>7.2f}")


def fleet_scenario(directory: Path, agents: int, horizon: float) -> Path:
    """A scenario file serving one dist-UCRL run of ``agents`` agents on RiverSwim-6."""
    path = directory / "fleet.toml"
    path.write_text(
        f'name = "fleet"\n[environment]\nkind = "riverswim"\n[run]\n'
        f'algorithms = ["dist-ucrl"]\nagents = [{agents}]\nseeds = 1\n'
        f'horizon = {horizon}\nengine = "actors"\n')
    return path


def part2(horizon: float, seeds: int) -> None:
    agents = 16
    with tempfile.TemporaryDirectory() as tmp:
        path = fleet_scenario(Path(tmp), agents, horizon)
        env = {**os.environ, "ACTORRL_TOKEN": secrets.token_urlsafe(16)}
        start = time.perf_counter()
        server = subprocess.Popen([CLI, "serve", "-s", str(path), "--port", "0"], env=env,
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        port = re.search(r":(\d+)$", server.stderr.readline().strip()).group(1)
        procs = [subprocess.Popen([CLI, "agent", "--url", f"http://127.0.0.1:{port}"],
                                  env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                  text=True) for _ in range(agents)]
        outs = [p.communicate(timeout=600)[0] for p in procs]
        out, _ = server.communicate(timeout=600)
        seconds = time.perf_counter() - start
    remote = float(re.search(r"per-agent regret ([\d.]+)", out).group(1))
    local = [actorrl.simulate(riverswim(6), agents=agents, horizon=horizon, seed=s,
                              engine="actors").average_regret[-1] for s in range(seeds)]
    ok = sum(o.startswith("agent ") for o in outs)
    print(f"\n{agents} `actorrl agent` processes + `actorrl serve`, RiverSwim-6, T = {horizon:g}: "
          f"{ok}/{agents} agents finished in {seconds:.1f} s wall")
    print(f"per-agent regret over HTTP (seed 0): {remote:.1f}; in-process seeds 0..{seeds - 1}: "
          f"{', '.join(f'{x:.1f}' for x in local)} (min {min(local):.1f}, max {max(local):.1f})")


def part3(horizon: float, agents: int) -> None:
    token = secrets.token_urlsafe(16)
    with tempfile.TemporaryDirectory() as tmp:
        path = fleet_scenario(Path(tmp), agents, horizon)
        env = {**os.environ, "ACTORRL_TOKEN": token}
        start = time.perf_counter()
        server = subprocess.Popen([CLI, "serve", "-s", str(path), "--port", "0",
                                   "--agent-timeout", "600"], env=env,
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        port = re.search(r":(\d+)$", server.stderr.readline().strip()).group(1)
        procs = [subprocess.Popen([CLI, "agent", "--url", f"http://127.0.0.1:{port}",
                                   "--retries", "20"], env=env, stdout=subprocess.PIPE,
                                  stderr=subprocess.PIPE, text=True) for _ in range(agents)]
        metrics = asyncio.run(last_metrics(f"http://127.0.0.1:{port}", token))
        outs = [p.communicate(timeout=1200)[0] for p in procs]
        out, _ = server.communicate(timeout=600)
        seconds = time.perf_counter() - start
    ok = sum(o.startswith("agent ") for o in outs)
    rounds = metrics["round_seconds"]
    print(f"\n{agents} `actorrl agent` processes on one `actorrl serve`, RiverSwim-6, "
          f"T = {horizon:g}: {ok}/{agents} agents finished in {seconds:.1f} s wall; "
          f"{metrics['rounds']} rounds; round latency from /v1/metrics: "
          f"p50 {rounds['p50'] * 1e3:.1f} ms, p95 {rounds['p95'] * 1e3:.1f} ms")
    print(out.strip())


async def last_metrics(url: str, token: str) -> dict:
    """``/v1/metrics`` polled until the run has finished: its last answer."""
    headers = {"Authorization": f"Bearer {token}"}
    last = None
    async with aiohttp.ClientSession() as session:
        while True:
            try:
                async with session.get(f"{url}/v1/metrics", headers=headers) as response:
                    last = await response.json()
                async with session.get(f"{url}/v1/status", headers=headers) as response:
                    if (await response.json())["state"] == "finished":
                        async with session.get(f"{url}/v1/metrics", headers=headers) as r:
                            return await r.json()
            except aiohttp.ClientError:
                if last is not None:
                    return last
            await asyncio.sleep(0.1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--horizon", type=float, default=20_000)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--processes", type=int, default=64)
    args = parser.parse_args()
    part1(args.horizon)
    part2(args.horizon, args.seeds)
    part3(args.horizon, args.processes)


if __name__ == "__main__":
    main()
