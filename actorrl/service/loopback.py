"""``simulate(transport="http")``: a real aiohttp coordinator on loopback and the agents
as real HTTP clients in the same process."""

from __future__ import annotations

import asyncio
import secrets
from typing import Any

import aiohttp
from aiohttp import web

from actorrl.result import SimulationResult
from actorrl.runtime.plan import RunPlan
from actorrl.service.remote import run_agent
from actorrl.service.server import CoordinatorService


async def run_over_http(plan: RunPlan, host: str = "127.0.0.1") -> SimulationResult:
    token = secrets.token_urlsafe(16)
    service = CoordinatorService(plan, token)
    runner = web.AppRunner(service.app(), access_log=None)
    await runner.setup()
    site = web.TCPSite(runner, host, 0)
    await site.start()
    port = runner.addresses[0][1]
    url = f"http://{host}:{port}"
    try:
        connector = aiohttp.TCPConnector(limit=0)
        async with aiohttp.ClientSession(connector=connector) as session:
            agents = asyncio.gather(*(run_agent(url, token, session=session)
                                      for _ in range(plan.agents)))
            ended = asyncio.create_task(service.done.wait())
            try:
                first: list[asyncio.Future[Any]] = [agents, ended]
                await asyncio.wait(first, return_when=asyncio.FIRST_COMPLETED)
                if service.error is not None:  # the coordinator failed: no agent hears more
                    agents.cancel()
                    await asyncio.gather(agents, return_exceptions=True)
                    raise service.error
                await agents  # an agent's failure is raised here
                await ended
            finally:
                ended.cancel()
    finally:
        await runner.cleanup()
    if service.result is None:
        raise service.error or RuntimeError("the coordinator ended without a result")
    return service.result
