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
    line = server.stderr.readline()
    match = re.search(r"on http://127\.0\.0\.1:(\d+)", line)
    assert match, line + server.stderr.read()
    return server, int(match.group(1))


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
