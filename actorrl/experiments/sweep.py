"""Expanding a scenario into runs, executing them, and writing a sweep's outputs."""

from __future__ import annotations

import dataclasses
import multiprocessing
import os
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import msgspec

from actorrl import topology as topologies
from actorrl.durations import DurationModel
from actorrl.experiments.scenario import EnvironmentSpec, Scenario, TopologySpec
from actorrl.result import SimulationResult
from actorrl.runtime.network import Faults
from actorrl.simulate import simulate

OnDone = Callable[["RunSpec", SimulationResult], None]


@dataclass(frozen=True)
class RunSpec:
    """One simulation of a sweep: everything :func:`actorrl.simulate` needs.

    Plain, picklable data (runs are sent to worker processes): ``speeds`` is
    ``simulate``'s argument itself, ``None``, a tuple of per-agent speeds or a
    :class:`~actorrl.durations.DurationModel` (a frozen dataclass). In gossip mode
    (``mode="gossip"``) ``topology`` is a name of :data:`actorrl.topology.NAMES` or an
    edge list ``((u, v), ...)``, and ``faults`` an :class:`actorrl.Faults` (a frozen
    dataclass) or ``None``.
    """

    environment: EnvironmentSpec
    algorithm: str
    agents: int
    seed: int
    horizon: int | float
    engine: str = "reference"
    period: int | None = None
    checkpoints: int | None = None
    speeds: tuple[float, ...] | DurationModel | None = None
    latency: float = 0.0
    trigger: str = "paper"
    mode: str = "central"
    topology: TopologySpec | None = None
    broadcast: str = "flood"
    faults: Faults | None = None

    def simulate_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of ``actorrl.simulate`` (besides the MDP)."""
        kwargs: dict[str, Any] = {
            "algorithm": self.algorithm,
            "agents": self.agents,
            "horizon": self.horizon,
            "seed": self.seed,
            "engine": self.engine,
        }
        if self.algorithm == "periodic":
            kwargs["period"] = self.period
        if self.checkpoints is not None:
            kwargs["checkpoints"] = self.checkpoints
        if self.speeds is not None:
            kwargs["speeds"] = self.speeds
        if self.latency != 0:
            kwargs["latency"] = self.latency
        if self.trigger != "paper":
            kwargs["trigger"] = self.trigger
        if self.mode != "central":
            kwargs["mode"] = self.mode
            if self.topology is not None:
                kwargs["topology"] = self.topology
            if self.broadcast != "flood":
                kwargs["broadcast"] = self.broadcast
            if self.faults is not None:
                kwargs["faults"] = self.faults
        return kwargs

    def label(self) -> str:
        """A short name such as ``dist-ucrl M=4 seed=0`` (``... latency=1`` with a latency,
        ``... gossip ring`` in gossip mode)."""
        label = f"{self.algorithm} M={self.agents} seed={self.seed}"
        if self.latency:
            label += f" latency={self.latency:g}"
        if self.mode == "central":
            return label
        name = self.topology if isinstance(self.topology, str) else "edge list"
        tree = ", spanning-tree" if self.broadcast != "flood" else ""
        return f"{label} {self.mode} {name or 'complete'}{tree}"

    @property
    def cost(self) -> float:
        """Relative amount of work (agent-steps), used to start long runs first."""
        speeds = self.speeds.speeds if isinstance(self.speeds, DurationModel) else self.speeds
        total_speed = float(sum(speeds)) if speeds is not None else float(self.agents)
        return total_speed * float(self.horizon)


class RunError(RuntimeError):
    """A run of the sweep failed; ``error`` (also ``__cause__``) is the original exception."""

    def __init__(self, spec: RunSpec, error: BaseException) -> None:
        self.spec = spec
        self.error = error
        super().__init__(f"run {spec.label()} failed: {error}")


def expand(scenario: Scenario) -> list[RunSpec]:
    """All runs of a scenario: algorithms x agents x topologies x latencies x seeds, in that
    nesting order (one topology, ``None``, in central mode; one latency unless
    ``run.latency`` is a list)."""
    run = scenario.run
    speeds = run.speeds_argument()
    faults = run.faults_argument()
    broadcast = run.broadcast or "flood"
    return [
        RunSpec(
            environment=scenario.environment,
            algorithm=algorithm,
            agents=agents,
            seed=seed,
            horizon=run.horizon,
            engine=run.engine,
            period=run.period,
            checkpoints=run.checkpoints,
            speeds=speeds,
            latency=latency,
            trigger=run.trigger,
            mode=run.mode,
            topology=topology,
            broadcast=broadcast,
            faults=faults,
        )
        for algorithm in run.algorithms
        for agents in run.agents
        for topology in run.topology_values
        for latency in run.latency_values
        for seed in run.seed_values
    ]


_MDP_CACHE: dict[bytes, Any] = {}


def _mdp(environment: EnvironmentSpec) -> Any:
    """The environment's MDP, built once per process."""
    key = msgspec.json.encode(environment)
    if key not in _MDP_CACHE:
        _MDP_CACHE[key] = environment.build()
    return _MDP_CACHE[key]


def execute(spec: RunSpec) -> SimulationResult:
    """Run one simulation (in this process).

    Results are labelled with the settings a :class:`SimulationResult` does not carry, so
    that summaries and figures (which only see results) keep configurations apart:
    a non-zero latency in ``details["latency"]``, a random step-duration model in
    ``details["durations"]`` (``{"kind": "lognormal", "sigma": 0.5}``), and in gossip mode
    the algorithm as requested (gossip mode reports ``"ucrl2"`` runs as ``"dist-ucrl"``,
    the same trajectory at M = 1) and an explicit edge list in ``details["edges"]`` (the
    runtime names every edge list ``"edges"``).
    """
    result = simulate(_mdp(spec.environment), **spec.simulate_kwargs())
    changes: dict[str, Any] = {}
    details: dict[str, Any] = {}
    if spec.latency:
        details["latency"] = float(spec.latency)
    if isinstance(spec.speeds, DurationModel) and spec.speeds.kind != "constant":
        model: dict[str, Any] = {"kind": spec.speeds.kind}
        if spec.speeds.kind == "lognormal":
            model["sigma"] = float(spec.speeds.sigma)
        details["durations"] = model
    if spec.mode != "central":
        if result.algorithm != spec.algorithm:
            changes["algorithm"] = spec.algorithm
        if spec.topology is not None and not isinstance(spec.topology, str):
            edges = topologies.from_edges(spec.agents, spec.topology).edges
            details["edges"] = [list(e) for e in edges]
    if details:
        changes["details"] = {**result.details, **details}
    return dataclasses.replace(result, **changes) if changes else result


def run_all(
    specs: Sequence[RunSpec], *, jobs: int = 1, on_done: OnDone | None = None
) -> list[SimulationResult]:
    """Execute ``specs`` and return their results in the same order.

    ``jobs == 1`` runs everything in this process; otherwise a pool of ``jobs`` worker
    processes (spawned, so they are safe whatever threads this process runs) takes the
    most expensive runs first. ``on_done(spec, result)`` is called in this process as each
    run completes. The first failure (or an interrupt) stops every other run, finished
    ones aside, and raises :class:`RunError`.
    """
    if jobs < 1:
        raise ValueError(f"jobs must be >= 1, got {jobs}")
    callback = on_done or (lambda spec, result: None)
    if jobs == 1 or len(specs) <= 1:
        return [_in_process(spec, callback) for spec in specs]
    return _in_pool(specs, jobs, callback)


def _in_process(spec: RunSpec, on_done: OnDone) -> SimulationResult:
    try:
        result = execute(spec)
    except Exception as exc:
        raise RunError(spec, exc) from exc
    on_done(spec, result)
    return result


def _in_pool(specs: Sequence[RunSpec], jobs: int, on_done: OnDone) -> list[SimulationResult]:
    results: list[SimulationResult | None] = [None] * len(specs)
    order = sorted(range(len(specs)), key=lambda i: -specs[i].cost)
    context = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(
        max_workers=min(jobs, len(specs)),
        mp_context=context,
        initializer=_exit_with_parent,
        initargs=(os.getpid(),),
    )
    try:
        futures = {pool.submit(execute, specs[i]): i for i in order}
        for future in as_completed(futures):
            i = futures[future]
            try:
                results[i] = result = future.result()
            except Exception as exc:
                raise RunError(specs[i], exc) from exc
            on_done(specs[i], result)
    except BaseException:
        _terminate(pool)
        raise
    pool.shutdown()
    return [r for r in results if r is not None]


def _exit_with_parent(parent: int, period: float = 0.5) -> None:
    """Pool worker initializer: exit once the sweep's process is gone.

    A worker whose parent was killed (SIGKILL leaves no chance to stop the pool) would
    otherwise wait for work forever: it holds the write end of its own task queue, so it
    never sees end-of-file. A daemon thread checks the parent every ``period`` seconds
    (a compiled loop holding the GIL delays the check to the end of the current run).
    """

    def watch() -> None:
        while True:
            time.sleep(period)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="actorrl-exit-with-parent", daemon=True).start()


def _terminate(pool: ProcessPoolExecutor) -> None:
    """Stop the workers now, runs in flight included (compiled loops ignore signals)."""
    terminate = getattr(pool, "terminate_workers", None)  # Python >= 3.14
    if terminate is not None:
        terminate()
        return
    for process in list((getattr(pool, "_processes", None) or {}).values()):
        process.terminate()
    pool.shutdown(wait=False, cancel_futures=True)


def write_outputs(
    out_dir: str | Path, scenario: Scenario, results: Sequence[SimulationResult]
) -> list[Path]:
    """Write a sweep's resolved scenario, summary tables, figures and report from
    ``results``; return the paths (see :func:`actorrl.experiments.report.write_outputs`)."""
    from actorrl.experiments import report

    return report.write_outputs(out_dir, scenario.to_dict(), results)
