"""``actorrl.simulate``: the one entry point that runs a simulation on any engine."""

from __future__ import annotations

import math
import numbers

from actorrl.envs import TabularMDP
from actorrl.learn.evi import DEFAULT_MAX_ITER
from actorrl.learn.rules import ALGORITHM_RULES
from actorrl.result import SimulationResult
from actorrl.solve import optimal_gain

ALGORITHMS = tuple(ALGORITHM_RULES)
ENGINES = ("reference",)
MODES = ("central",)
TRANSPORTS = ("queue",)


def simulate(
    mdp: TabularMDP,
    algorithm: str = "dist-ucrl",
    agents: int = 1,
    horizon: float = 10_000,
    seed: int = 0,
    engine: str = "reference",
    speeds: object = None,
    latency: float = 0.0,
    mode: str = "central",
    topology: object = None,
    transport: str = "queue",
    period: int | None = None,
    checkpoints: int = 200,
    max_evi_iterations: int = DEFAULT_MAX_ITER,
) -> SimulationResult:
    """Run ``agents`` agents of ``algorithm`` on copies of ``mdp`` up to simulated time ``horizon``.

    Identical arguments give identical results. ``algorithm`` is one of ``"dist-ucrl"``,
    ``"mod-ucrl2"``, ``"ucrl2"`` (one agent) or ``"periodic"`` (a sync every ``period``
    steps). Regret is recorded at ``checkpoints`` evenly spaced simulated times.
    """
    if not isinstance(mdp, TabularMDP):
        raise TypeError(
            f"mdp must be an actorrl.envs.TabularMDP, got {type(mdp).__name__}; "
            "build one with actorrl.envs.from_arrays(P, r)"
        )
    _check_choice("algorithm", algorithm, ALGORITHMS)
    _check_choice("engine", engine, ENGINES)
    _check_choice("mode", mode, MODES)
    _check_choice("transport", transport, TRANSPORTS)
    agents = _positive_int("agents", agents)
    seed = _seed(seed)
    checkpoints = _positive_int("checkpoints", checkpoints)
    max_evi_iterations = _positive_int("max_evi_iterations", max_evi_iterations)
    if not isinstance(horizon, numbers.Real) or not math.isfinite(horizon) or horizon < 1:
        raise ValueError(f"horizon must be a finite number >= 1 (simulated time), got {horizon!r}")
    if algorithm == "ucrl2" and agents != 1:
        raise ValueError(
            f"algorithm='ucrl2' is single-agent, got agents={agents}; "
            "use 'dist-ucrl' or 'mod-ucrl2' for several agents"
        )
    if algorithm == "periodic":
        period = _positive_int("period", period)
    elif period is not None:
        raise ValueError(f"period is only used by algorithm='periodic', not {algorithm!r}")
    if speeds is not None or latency != 0.0 or topology is not None:
        raise ValueError(
            "the reference engine models equal speeds, zero latency and a central coordinator: "
            "leave speeds=None, latency=0.0 and topology=None"
        )

    from actorrl.engine.reference import simulate_reference

    return simulate_reference(
        mdp,
        algorithm=algorithm,
        agents=agents,
        horizon=math.floor(horizon),
        seed=seed,
        period=period or 0,
        n_checkpoints=checkpoints,
        gain=optimal_gain(mdp),
        max_evi_iterations=max_evi_iterations,
    )


def _check_choice(name: str, value: object, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, allowed))}; got {value!r}")


def _positive_int(name: str, value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def _seed(value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or not 0 <= value < 2**63:
        raise ValueError(f"seed must be an integer in [0, 2**63), got {value!r}")
    return int(value)
