"""Helpers of the process tests: ``actorrl serve`` / ``actorrl agent`` subprocesses."""

from __future__ import annotations

import asyncio
import os
import re
import subprocess
import sys
from pathlib import Path

import aiohttp
from service_support import AUTH, TOKEN

import actorrl

CLI = [str(Path(sys.executable).parent / "actorrl")]
SCENARIO = """
name = "fleet"
[environment]
kind = "riverswim"
[run]
algorithms = ["dist-ucrl"]
agents = [{agents}]
seeds = 1
horizon = {horizon}
engine = "actors"
"""


def start_server(tmp_path, agents, horizon, *extra, port=0, env=None):
    path = tmp_path / "fleet.toml"
    path.write_text(SCENARIO.format(agents=agents, horizon=horizon))
    env = {**(env or os.environ), "ACTORRL_TOKEN": TOKEN}
    server = subprocess.Popen([*CLI, "serve", "-s", str(path), "--port", str(port), *extra],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    return server, serving_port(server)


def serving_port(server: subprocess.Popen) -> int:
    """The port of ``actorrl serve``'s "serving ... on http://127.0.0.1:PORT" line (after
    the first-run notice, which a cold kernel cache prints first)."""
    line = server.stderr.readline()
    if line.startswith("compiling kernels, first run only"):
        line = server.stderr.readline()
    match = re.search(r"on http://127\.0\.0\.1:(\d+)", line)
    if match is None:
        server.kill()
        _, rest = server.communicate()
        raise AssertionError(line + rest)
    return int(match.group(1))


def start_agents(port, count, *extra):
    env = {**os.environ, "ACTORRL_TOKEN": TOKEN}
    return [subprocess.Popen([*CLI, "agent", "--url", f"http://127.0.0.1:{port}", *extra],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
            for _ in range(count)]


def status(port):
    async def get():
        async with aiohttp.ClientSession() as session, session.get(
                f"http://127.0.0.1:{port}/v1/status", headers=AUTH) as response:
            return await response.json()

    try:
        return asyncio.run(get())
    except aiohttp.ClientError:
        return None


def finish(processes, timeout=120):
    outputs = []
    for process in processes:
        out, err = process.communicate(timeout=timeout)
        outputs.append((process.returncode, out, err))
    return outputs


def reference(agents, horizon):
    return actorrl.simulate(actorrl.envs.riverswim(6), agents=agents, horizon=horizon, seed=0,
                            engine="actors")
