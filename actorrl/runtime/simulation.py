"""``simulate(engine="actors")``: agents and a coordinator as asyncio actors."""

from __future__ import annotations

import asyncio

import numpy as np

from actorrl.durations import DurationModel
from actorrl.kernels.step import sampling_table
from actorrl.result import SimulationResult, checkpoint_times
from actorrl.runtime.agent import AgentActor, Environment
from actorrl.runtime.clock import VirtualClock
from actorrl.runtime.coordinator import Coordinator
from actorrl.runtime.transport.queue import QueueTransport


def simulate_actors(
    mdp,
    *,
    algorithm: str,
    agents: int,
    horizon: float,
    seed: int,
    durations: DurationModel,
    latency: float,
    period: int,
    n_checkpoints: int,
    gain: float,
    max_evi_iterations: int,
    speed_aware: bool = False,
) -> SimulationResult:
    """Run the actor runtime on asyncio queues in simulated time (arguments validated)."""
    return run_event_loop(
        _run(mdp, algorithm, agents, horizon, seed, durations, latency, period, n_checkpoints,
             gain, max_evi_iterations, speed_aware)
    )


def run_event_loop(coroutine):
    """Run ``coroutine`` on uvloop where it is installed (Linux, macOS), else on asyncio's
    default loop; the results are the same, uvloop only dispatches faster."""
    try:
        import uvloop
    except ImportError:
        return asyncio.run(coroutine)
    return uvloop.run(coroutine)


async def _run(mdp, algorithm, agents, horizon, seed, durations, latency, period,
               n_checkpoints, gain, max_evi_iterations, speed_aware) -> SimulationResult:
    env = Environment(
        sampling_table(mdp.transitions),
        np.ascontiguousarray(mdp.rewards, dtype=np.float64),
        not mdp.deterministic_rewards,
        sampling_table(mdp.initial),
        gain,
    )
    speeds = durations.speeds_for(agents)
    checkpoints = checkpoint_times(horizon, n_checkpoints)
    interleaved = algorithm == "mod-ucrl2"
    transport = QueueTransport(agents, protocol=not interleaved)
    clock = VirtualClock()
    actors = []
    for i in range(agents):
        if algorithm in ("periodic", "mod-ucrl2"):
            scale, share = 0.0, 1.0  # no agent-side trigger
        elif speed_aware:
            scale, share = float(speeds.sum()), float(speeds[i])
        else:
            scale, share = float(agents), 1.0
        actors.append(AgentActor(i, env, seed, durations.kind_code, float(speeds[i]),
                                 durations.sigma, scale, share, checkpoints,
                                 report_steps=interleaved, transport=transport, clock=clock))
    coordinator = Coordinator(
        mdp.n_states, mdp.n_actions, agents, float(horizon), transport, latency=latency,
        period=float(period) if algorithm == "periodic" else None,
        interleaved=interleaved,
        max_evi_iterations=max_evi_iterations,
    )
    tasks = [asyncio.create_task(actor.run()) for actor in actors]
    log = await coordinator.run()
    await asyncio.gather(*tasks)
    reports = log.reports
    accounting = transport.accounting
    triggers = [r.triggers for r in reports]
    if interleaved:  # one modelled exchange per agent-step; the server triggers
        exchanges = sum(r.steps for r in reports)
        accounting.add_modelled("observation", exchanges)
        accounting.add_modelled("action", exchanges)
        triggers = coordinator.server_triggers
    return SimulationResult(
        algorithm=algorithm,
        engine="actors",
        mode="central",
        agents=agents,
        horizon=float(horizon),
        seed=seed,
        n_states=mdp.n_states,
        n_actions=mdp.n_actions,
        optimal_gain=gain,
        checkpoints=checkpoints,
        regret=np.array([r.regret for r in reports]),
        pseudo_regret=np.array([r.pseudo_regret for r in reports]),
        sync_times=np.array(log.times),
        sync_samples=np.array(log.samples, dtype=np.int64),
        policies=np.array(log.policies, dtype=np.int64),
        steps=np.array([r.steps for r in reports], dtype=np.int64),
        triggers=np.array(triggers, dtype=np.int64),
        evi_iterations=np.array(log.evi_iterations, dtype=np.int64),
        messages=dict(accounting.messages),
        bytes=dict(accounting.bytes),
        control_messages=dict(accounting.control_messages),
        wasted_steps=sum(r.wasted_steps for r in reports),
        trigger="speed-aware" if speed_aware else "paper",
        speeds=speeds,
    )
