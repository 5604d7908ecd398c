"""A remote agent: joins a coordinator over HTTP and runs the same agent actor as
in-process, pacing its steps on the wall clock."""

from __future__ import annotations

import time

import aiohttp
import msgspec

from actorrl.runtime import messages as msg
from actorrl.runtime.clock import VirtualClock, WallClock
from actorrl.runtime.transport.http import HttpAgentTransport
from actorrl.service import api


async def run_agent(url: str, token: str, *, agent: int | None = None,
                    seconds_per_unit: float = 0.0, retries: int = 8,
                    session: aiohttp.ClientSession | None = None) -> msg.Report:
    """Join (or rejoin as ``agent``) and serve until the run ends; returns the report.

    ``seconds_per_unit`` paces the agent: simulated time ``t`` is reached ``t`` times
    that many seconds after it joined (0: as fast as the coordinator allows). A process
    that takes over a silent agent's slot goes on from that agent's last upload, paced
    from its simulated time then.
    """
    own = session is None
    session = session or aiohttp.ClientSession()
    try:
        transport = HttpAgentTransport(session, url, token, agent if agent is not None else -1,
                                       retries=retries)
        joined = await transport.request("POST", "/v1/join",
                                         data=msgspec.json.encode(api.JoinRequest(agent)))
        reply = msgspec.convert(joined, api.JoinResponse)
        transport.identify(reply.agent, reply.key)

        async def rejoin() -> None:
            await transport.request("POST", "/v1/join",
                                    data=msgspec.json.encode(api.JoinRequest(reply.agent)))

        transport.on_reconnect = rejoin
        plan = reply.plan
        actor = plan.agent(reply.agent, plan.environment(), transport, VirtualClock())
        if reply.resume is not None:  # a replacement: go on from the agent's last upload
            actor.restore(reply.resume)
        if seconds_per_unit > 0:  # the pace starts now, at the agent's simulated time
            actor.clock = WallClock(seconds_per_unit, start=time.monotonic()
                                    - actor.simulated_time * seconds_per_unit)
        transport.checkpoint = actor.checkpoint
        await actor.run()
        await transport.close()
        return actor.report()
    finally:
        if own:
            await session.close()
