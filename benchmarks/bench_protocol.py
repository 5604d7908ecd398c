"""Where the actor runtime's time goes, against the floor of its message protocol.

    python benchmarks/bench_protocol.py [--repeat 10] [--horizon 100000] [--agents 16]

RiverSwim-6, dist-UCRL, equal speeds. Prints, per agent and sync round, side by side
in one run:

- the actor runtime's whole cost and the reference engine's;
- the agents' compiled calls (stepping, cut-backs, uploads, new epochs), timed inside
  an actor run (the clock's own cost, about 0.1 µs a call, included), and the entry
  cost those calls would have with nothing to do;
- the *messaging floor*: the same number of exchanges (coordinator → every agent →
  coordinator) between the same number of asyncio tasks over the runtime's mailboxes,
  with no work done, on the event loop the runtime uses;
- what is left: the Python that carries the protocol's messages and decisions, and the
  run's set-up (plan, agents, result).

The last line is the actor/reference ratio that a runtime with no such Python at all
would reach: a bound on what trimming that Python can give.
"""

from __future__ import annotations

import asyncio
import time

import numpy as np
from timing import best_of_interleaved, riverswim_options

import actorrl
from actorrl.envs import riverswim
from actorrl.kernels import core
from actorrl.runtime import simulation
from actorrl.runtime.clock import VirtualClock
from actorrl.runtime.plan import RunPlan
from actorrl.runtime.transport.mailbox import Mailbox
from actorrl.runtime.transport.queue import QueueTransport
from actorrl.simulate import plan_run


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


def _timed_calls(mdp, common: dict) -> float:
    """Seconds an actor run spends in its agents' compiled calls."""
    spent = [0.0]
    clock = time.perf_counter
    entries = core.entries

    def timed(call):
        def run(*args):
            start = clock()
            try:
                return call(*args)
            finally:
                spent[0] += clock() - start
        return run

    core.entries = lambda t: core.Entries(*map(timed, entries(t)))
    try:
        actorrl.simulate(mdp, engine="actors", **common)
    finally:
        core.entries = entries
    return spent[0]


def main() -> None:
    args, common = riverswim_options(__doc__.splitlines()[0])
    mdp = riverswim(6)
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
    calls = _call_floor(plan_run(mdp, **common))
    advances = res.control_messages["advance"]
    call_floor = (advances * calls["advance"] + res.messages["pause"] * calls["cut_and_take"]
                  + res.messages["policy"] * calls["begin_epoch"])
    compiled = min(_timed_calls(mdp, common) for _ in range(args.repeat))
    glue = actors - floor - compiled
    per = 1e6 / (m * rounds)
    print(f"RiverSwim-6, dist-UCRL, M = {m}, T = {args.horizon:g}, best of {args.repeat}: "
          f"{rounds} rounds, {exchanges / rounds:.2f} exchanges per round")
    print(f"{'':<42} {'ms':>8} {'us/agent/round':>15}")
    for name, seconds in (("reference engine", reference), ("actor runtime", actors),
                          ("  agents' compiled calls, in the run", compiled),
                          ("    of which their entry with nothing to do", call_floor),
                          ("  messaging floor (mailboxes, no work)", floor),
                          ("  protocol Python and set-up (the rest)", glue)):
        print(f"{name:<42} {seconds * 1e3:>8.1f} {seconds * per:>15.2f}")
    print(f"\nactors / reference: {reference / actors:.2f}x; with no protocol Python at all: "
          f"{reference / (actors - glue):.2f}x")


if __name__ == "__main__":
    main()
