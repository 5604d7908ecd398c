"""``simulate(engine="actors")``: agents and a coordinator as asyncio actors."""

from __future__ import annotations

import asyncio

from actorrl.result import SimulationResult
from actorrl.runtime.clock import VirtualClock
from actorrl.runtime.plan import RunPlan
from actorrl.runtime.runahead import HINTED_WINDOWS
from actorrl.runtime.transport.queue import QueueTransport


def simulate_actors(plan: RunPlan, *, transport: str = "queue") -> SimulationResult:
    """Run the actor runtime in simulated time: over in-process mailboxes, or over HTTP on
    loopback (``transport="http"``)."""
    if transport == "http":
        from actorrl.service.loopback import run_over_http

        return run_event_loop(run_over_http(plan))
    return run_event_loop(_run_in_process(plan))


def run_event_loop(coroutine):
    """Run ``coroutine`` on uvloop where it is installed (Linux, macOS), else on asyncio's
    default loop; the results are the same, uvloop only dispatches faster."""
    try:
        import uvloop
    except ImportError:
        return asyncio.run(coroutine)
    return uvloop.run(coroutine)


async def _run_in_process(plan: RunPlan) -> SimulationResult:
    transport = QueueTransport(plan.agents, protocol=not plan.interleaved)
    clock = VirtualClock()
    env = plan.environment()
    grid = plan.grid
    hint = plan.stop_hint()  # the agents step one after the other: they share it
    checkpoints = plan.checkpoint_ticks(grid)
    actors = [plan.agent(i, env, transport, clock, grid, hint, checkpoints)
              for i in range(plan.agents)]
    coordinator = plan.coordinator(transport, env=env, windows=HINTED_WINDOWS)
    agents = [asyncio.create_task(actor.run()) for actor in actors]
    log = await result_or_first_failure(asyncio.create_task(coordinator.run()), agents)
    return plan.result(log, transport.accounting, coordinator.server_triggers)


async def result_or_first_failure(main: asyncio.Task, others: list[asyncio.Task]):
    """``main``'s result once it and ``others`` have all ended; if one of them fails first,
    the rest are cancelled and its exception is raised (an agent that fails would
    otherwise leave the coordinator waiting for it forever)."""
    tasks = [main, *others]
    done, _ = await asyncio.wait(tasks, return_when=asyncio.FIRST_EXCEPTION)
    failed = next((t for t in tasks if t in done and t.exception() is not None), None)
    if failed is not None:
        for task in tasks:
            task.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)
        raise failed.exception()  # type: ignore[misc]
    return main.result()
