"""Where the actor runtime's time goes, against the floor of its message protocol.

    python benchmarks/bench_protocol.py [--repeat 10] [--horizon 100000] [--agents 16]

RiverSwim-6, dist-UCRL, equal speeds. Prints, per agent and sync round, side by side
in one run:

- the actor runtime's whole cost and the reference engine's;
- the *messaging floor*: the same number of exchanges (coordinator → every agent →
  coordinator) between the same number of asyncio tasks over the runtime's mailboxes,
  with no work done, on the event loop the runtime uses;
- the floor of the compiled calls an agent makes each round (their entry cost, with
  nothing to step or upload);
- the stepping itself (the agents' steps, taken in one window each);
- what is left: the Python that carries the protocol's messages and decisions.

The last line is the actor/reference ratio that a runtime with no such Python at all
would reach: a bound on what trimming that Python can give.
"""

from __future__ import annotations

import argparse
import asyncio
import time

import numpy as np
from timing import best_of_interleaved

import actorrl
from actorrl.envs import riverswim
from actorrl.runtime import simulation
from actorrl.runtime.clock import VirtualClock
from actorrl.runtime.plan import RunPlan
from actorrl.runtime.transport.mailbox import Mailbox
from actorrl.runtime.transport.queue import QueueTransport


async def _exchanges(agents: int, exchanges: int) -> float:
    """Seconds for ``exchanges`` rounds of one message to each of ``agents`` tasks and
    one back from each."""
    boxes: list[Mailbox] = [Mailbox() for _ in range(agents)]
    inbox: Mailbox = Mailbox()

    async def agent(box: Mailbox) -> None:
        while (message := await box.get()) is not None:
            inbox.put(message)

    tasks = [asyncio.create_task(agent(box)) for box in boxes]
    start = time.perf_counter()
    for n in range(exchanges):
        for box in boxes:
            box.put(n)
        for _ in range(agents):
            await inbox.get()
    seconds = time.perf_counter() - start
    for box in boxes:
        box.put(None)
    await asyncio.gather(*tasks)
    return seconds


def _plan(mdp, **common) -> RunPlan:
    """The plan ``simulate`` builds for these arguments (captured from a short run)."""
    captured: list[RunPlan] = []
    run = simulation._run_in_process

    async def capture(plan: RunPlan):
        captured.append(plan)
        return await run(plan)

    simulation._run_in_process = capture
    try:
        actorrl.simulate(mdp, engine="actors", **{**common, "horizon": 10.0})
    finally:
        simulation._run_in_process = run
    return captured[0]


def _call_floor(plan: RunPlan, repeat: int = 20_000) -> dict[str, float]:
    """Seconds per compiled entry call of an agent with nothing to step or upload."""
    agent = plan.agent(0, plan.environment(), QueueTransport(1), VirtualClock(), plan.grid)
    policy = np.zeros_like(agent.policy)
    visits = np.zeros_like(agent.epoch_start)
    calls = {
        "advance": lambda: agent._advance(agent.tables, 0.0, 0.0),
        "cut_and_take": lambda: agent._cut_and_take(agent.tables, 0.0),
        "begin_epoch": lambda: agent._begin(agent.tables, policy, visits),
    }
    floor = {}
    for name, call in calls.items():
        best = float("inf")
        for _ in range(5):
            start = time.perf_counter()
            for _ in range(repeat):
                call()
            best = min(best, (time.perf_counter() - start) / repeat)
        floor[name] = best
    return floor


def _stepping(plan: RunPlan, steps: int, repeat: int) -> float:
    """Seconds to take ``steps`` agent-steps in one window per agent (the run's final
    policy, no trigger), spread over the run's agents."""
    env = plan.environment()
    policy = np.array([1] * env.n_states, dtype=np.int64)  # RiverSwim: swim right
    visits = np.full((env.n_states, env.n_actions), 2**40, dtype=np.int64)
    per_agent = steps // plan.agents
    best = float("inf")
    for _ in range(repeat):
        agents = [plan.agent(i, env, QueueTransport(plan.agents), VirtualClock(), plan.grid)
                  for i in range(plan.agents)]
        for agent in agents:
            agent.begin_epoch(1, policy, visits)
        until = plan.grid.ticks(float(per_agent))
        start = time.perf_counter()
        for agent in agents:
            agent.advance(until, until)
        best = min(best, time.perf_counter() - start)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=10)
    parser.add_argument("--horizon", type=float, default=100_000)
    parser.add_argument("--agents", type=int, default=16)
    args = parser.parse_args()
    mdp = riverswim(6)
    common = {"agents": args.agents, "horizon": args.horizon, "seed": 0}
    runs = {engine: (lambda engine=engine: actorrl.simulate(mdp, engine=engine, **common))
            for engine in ("reference", "actors")}
    figures = best_of_interleaved(runs, args.repeat)
    reference, _ = figures["reference"]
    actors, res = figures["actors"]
    rounds = res.sync_rounds
    m = args.agents
    exchanges = res.control_messages["advance"] // m + res.messages["pause"] // m
    floor = min(simulation.run_event_loop(_exchanges(m, exchanges))
                for _ in range(args.repeat))
    calls = _call_floor(_plan(mdp, **common))
    advances = res.control_messages["advance"]
    call_floor = (advances * calls["advance"] + res.messages["pause"] * calls["cut_and_take"]
                  + res.messages["policy"] * calls["begin_epoch"])
    steps = int(res.steps.sum()) + res.wasted_steps
    stepping = _stepping(_plan(mdp, **common), steps, args.repeat)
    glue = actors - floor - call_floor - stepping
    per = 1e6 / (m * rounds)
    print(f"RiverSwim-6, dist-UCRL, M = {m}, T = {args.horizon:g}, best of {args.repeat}: "
          f"{rounds} rounds, {exchanges / rounds:.2f} exchanges per round")
    print(f"{'':<42} {'ms':>8} {'us/agent/round':>15}")
    for name, seconds in (("reference engine", reference), ("actor runtime", actors),
                          ("  messaging floor (mailboxes, no work)", floor),
                          ("  compiled calls' entry floor", call_floor),
                          ("  stepping (kept and wasted steps)", stepping),
                          ("  protocol Python (the rest)", glue)):
        print(f"{name:<42} {seconds * 1e3:>8.1f} {seconds * per:>15.2f}")
    print(f"\nactors / reference: {reference / actors:.2f}x; with no protocol Python at all: "
          f"{reference / (actors - glue):.2f}x")


if __name__ == "__main__":
    main()
