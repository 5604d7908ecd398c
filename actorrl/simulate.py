"""``actorrl.simulate``: the one entry point that runs a simulation on any engine."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from actorrl.config import ALGORITHMS, RunConfig
from actorrl.envs import TabularMDP
from actorrl.learn import registry
from actorrl.learn.evi import DEFAULT_MAX_ITER
from actorrl.result import SimulationResult
from actorrl.solve import is_communicating, optimal_gain, require_communicating

if TYPE_CHECKING:
    from actorrl.durations import DurationModel
    from actorrl.runtime.network import Faults
    from actorrl.runtime.plan import RunPlan
    from actorrl.topology import Topology

__all__ = ["ALGORITHMS", "plan_run", "run", "simulate"]


def simulate(
    mdp: TabularMDP,
    algorithm: str = "dist-ucrl",
    agents: int = 1,
    horizon: float = 10_000,
    seed: int = 0,
    engine: str = "reference",
    speeds: Sequence[float] | np.ndarray | DurationModel | None = None,
    latency: float = 0.0,
    mode: str = "central",
    topology: str | Sequence[Sequence[int]] | Topology | None = None,
    transport: str = "queue",
    period: int | None = None,
    trigger: str = "paper",
    broadcast: str = "flood",
    faults: Faults | None = None,
    checkpoints: int = 200,
    max_evi_iterations: int = DEFAULT_MAX_ITER,
    learner: str = "paper",
    learner_params: dict[str, float] | None = None,
) -> SimulationResult:
    """Run ``agents`` agents of ``algorithm`` on copies of ``mdp`` up to simulated time ``horizon``.

    Identical arguments give identical results. ``algorithm`` is one of ``"dist-ucrl"``,
    ``"mod-ucrl2"``, ``"ucrl2"`` (one agent) or ``"periodic"`` (a sync every ``period``
    steps). Regret is recorded at ``checkpoints`` evenly spaced simulated times.

    ``engine="reference"`` is the compiled lock-step oracle (unit speeds, instant pause);
    ``engine="actors"`` runs asyncio agent actors at the ``speeds`` given (a list, or a
    duration model from :mod:`actorrl.durations`) with broadcast ``latency``. A speed is
    the decimal written (``0.7`` is 7/10): with constant durations agent ``i``'s steps end
    at the exact times ``n / v_i`` and it makes ``floor(v_i T)`` of them; speeds whose
    exact time grid does not fit 64-bit times are refused
    (:class:`~actorrl.runtime.clock.GridOverflow`).
    ``trigger="speed-aware"`` (dist-UCRL on the actors engine) replaces the paper's
    ``nu_i >= max(1, N) / M`` by ``nu_i >= max(1, N) v_i / sum(v)``.
    ``mode="gossip"`` runs dist-UCRL with no coordinator on a peer-to-peer ``topology``
    (``latency`` is then per hop; ``broadcast="flood"`` or ``"spanning-tree"``; seeded
    message ``faults`` from :class:`actorrl.Faults`).
    ``learner`` names what each synchronisation computes from the pooled counts
    (:func:`actorrl.learn.names`: ``"paper"``, the paper's confidence set, by default),
    with ``learner_params`` overriding its parameters' defaults; every engine, mode and
    transport runs every learner, under the ``algorithm``'s trigger.

    The options make up a :class:`~actorrl.config.RunConfig`, validated before anything
    runs (a bad one raises :class:`~actorrl.errors.ConfigError`, a ``ValueError``, naming
    the option) and returned as the result's ``config``.
    """
    # speeds and topology go in as given (a list, an array, a Topology): run() checks the
    # configuration, which normalises them to RunConfig's tuples
    raw: dict[str, Any] = {"speeds": speeds, "topology": topology}
    config = RunConfig(
        algorithm=algorithm, agents=agents, horizon=horizon, seed=seed, engine=engine,
        latency=latency, mode=mode, transport=transport, period=period, trigger=trigger,
        broadcast=broadcast, faults=faults, **raw,
        checkpoints=checkpoints, max_evi_iterations=max_evi_iterations, learner=learner,
        learner_params=learner_params or {},
    )
    return run(mdp, config)


def run(mdp: TabularMDP, config: RunConfig) -> SimulationResult:
    """Run ``config`` on ``mdp`` (``config`` is validated first); the result carries the
    validated configuration as its ``config``."""
    _check_mdp(mdp)
    config = config.checked()
    if config.mode == "gossip":
        result = _gossip(mdp, config)
    elif config.engine == "reference":
        result = _reference(mdp, config)
    else:
        from actorrl.runtime.simulation import simulate_actors

        result = simulate_actors(_plan(mdp, config), transport=config.transport)
    return dataclasses.replace(result, config=config)


def plan(mdp: TabularMDP, config: RunConfig) -> RunPlan:
    """The :class:`~actorrl.runtime.plan.RunPlan` of a central run of ``config`` on the
    actor runtime (validated; nothing runs)."""
    _check_mdp(mdp)
    config = config.checked()
    if config.mode != "central" or config.engine != "actors":
        raise ValueError("a planned run is a central run on the actor runtime: "
                         "engine='actors', mode='central'")
    return _plan(mdp, config)


def _plan(mdp: TabularMDP, config: RunConfig) -> RunPlan:
    """:func:`plan` of an MDP and a central actors configuration checked already."""
    from actorrl.runtime.plan import RunPlan

    return RunPlan.build(mdp, config, gain=optimal_gain(mdp))


def plan_run(mdp: TabularMDP, **arguments) -> RunPlan:
    """The validated :class:`~actorrl.runtime.plan.RunPlan` of a central actors run with
    ``simulate``'s arguments (what ``actorrl serve`` hands to the agents that join)."""
    return plan(mdp, RunConfig(**{"engine": "actors", **arguments}))


def _check_mdp(mdp: object) -> None:
    if not isinstance(mdp, TabularMDP):
        raise TypeError(
            f"mdp must be an actorrl.envs.TabularMDP, got {type(mdp).__name__}; "
            "build one with actorrl.envs.from_arrays(P, r)"
        )
    if not is_communicating(mdp):
        _refuse_non_communicating(mdp)


#: How many states a refusal lists before "..."
SHOWN = 8


def _refuse_non_communicating(mdp: TabularMDP) -> None:
    """Raise ValueError naming the states that break communication, and the fix."""
    adj = np.any(mdp.transitions > 0, axis=1)
    assert mdp.initial is not None  # a TabularMDP always has its start law
    start = mdp.initial > 0
    reached = _closure(adj, start)
    if not reached.all():
        states = np.flatnonzero(~reached)
        problem = f"states {_few(mdp, states)} are unreachable from the start distribution"
        fix = ("build it with from_gymnasium(env, prune_unreachable=True) (in a scenario "
               "file: prune_unreachable = true) to drop them, or add transitions into them")
    else:
        back = _closure(adj.T, start)
        if back.all():
            require_communicating(mdp)  # some start states cannot reach each other
        states = np.flatnonzero(~back)
        problem = (f"no policy leads from states {_few(mdp, states)} back to the start "
                   "distribution")
        fix = "add transitions with positive probability out of them"
    raise ValueError(
        f"the MDP {mdp.name!r} is not communicating: {problem}. UCRL's regret guarantees "
        f"need every state to reach every other: {fix}"
    )


def _closure(adj: np.ndarray, seen: np.ndarray) -> np.ndarray:
    """The states reachable from the mask ``seen`` along ``adj`` (themselves included)."""
    seen = seen.copy()
    frontier = seen.copy()
    while frontier.any():
        frontier = adj[frontier].any(axis=0) & ~seen
        seen |= frontier
    return seen


def _few(mdp: TabularMDP, states: np.ndarray) -> str:
    """The first :data:`SHOWN` of ``states``, each with its name unless that is the
    default (``5`` or ``s5``), then ``... (K of S)`` if there are more."""
    names = mdp.state_names or ()
    shown = [str(s) if not names or names[s] in (str(s), f"s{s}") else f"{s} ({names[s]!r})"
             for s in states[:SHOWN].tolist()]
    more = f", ... ({len(states)} of {mdp.n_states})" if len(states) > SHOWN else ""
    return ", ".join(shown) + more


def _gossip(mdp: TabularMDP, c: RunConfig) -> SimulationResult:
    from actorrl.runtime import gossip
    from actorrl.runtime.network import Faults

    return gossip.simulate_gossip(
        mdp, agents=c.agents, horizon=c.horizon, seed=c.seed, durations=c.durations,
        latency=c.latency, n_checkpoints=c.checkpoints, gain=optimal_gain(mdp),
        max_evi_iterations=c.max_evi_iterations, topology=c.graph(), broadcast=c.broadcast,
        faults=c.faults or Faults(), algorithm=c.algorithm, learner=c.learner,
        learner_params=c.learner_params,
    )


def _reference(mdp: TabularMDP, c: RunConfig) -> SimulationResult:
    from actorrl.engine.reference import simulate_reference

    return simulate_reference(
        mdp, algorithm=c.algorithm, agents=c.agents, horizon=c.horizon, seed=c.seed,
        period=c.period or 0, n_checkpoints=c.checkpoints, gain=optimal_gain(mdp),
        max_evi_iterations=c.max_evi_iterations, learner=registry.get(c.learner),
        learner_params=c.learner_params,
    )
