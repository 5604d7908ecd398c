"""Summary statistics of a sweep: confidence intervals and one row per configuration.

Everything here is a pure function of a list of :class:`~actorrl.result.SimulationResult`,
so it works the same on fresh runs and on results read back from a store.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import msgspec
import numpy as np
from rich import box
from rich.table import Table

from actorrl.config import RunConfig
from actorrl.result import SimulationResult

# Two-sided 95% Student-t quantiles t_{0.975, df} for df = 1..30.
_T975 = (
    12.7062, 4.3027, 3.1824, 2.7764, 2.5706, 2.4469, 2.3646, 2.3060, 2.2622, 2.2281,
    2.2010, 2.1788, 2.1604, 2.1448, 2.1314, 2.1199, 2.1098, 2.1009, 2.0930, 2.0860,
    2.0796, 2.0739, 2.0687, 2.0639, 2.0595, 2.0555, 2.0518, 2.0484, 2.0452, 2.0423,
)  # fmt: skip
_Z975 = 1.959963984540054


def t_quantile_975(df: int) -> float:
    """The 0.975 quantile of Student's t with ``df`` degrees of freedom.

    A table for ``df <= 30``, beyond it the Cornish-Fisher expansion around the normal
    quantile (absolute error below 1e-7).
    """
    if df < 1:
        raise ValueError(f"degrees of freedom must be >= 1, got {df}")
    if df <= len(_T975):
        return _T975[df - 1]
    z = _Z975
    terms = (
        (z**3 + z) / 4,
        (5 * z**5 + 16 * z**3 + 3 * z) / 96,
        (3 * z**7 + 19 * z**5 + 17 * z**3 - 15 * z) / 384,
        (79 * z**9 + 776 * z**7 + 1482 * z**5 - 1920 * z**3 - 945 * z) / 92160,
    )
    return z + sum(term / df ** (k + 1) for k, term in enumerate(terms))


def mean_ci(values: Iterable[float]) -> tuple[float, float | None]:
    """Mean and half-width of its 95% t confidence interval (``None`` for one value)."""
    x = np.asarray(list(values), dtype=float)
    if x.size == 0:
        raise ValueError("mean_ci needs at least one value")
    if x.size == 1:
        return float(x[0]), None
    half = t_quantile_975(x.size - 1) * float(x.std(ddof=1)) / math.sqrt(x.size)
    return float(x.mean()), half


GroupKey = str
"""A configuration: the canonical JSON of a run's configuration without its seed."""

_MAX_SHOWN_EDGES = 12


def config_of(result: SimulationResult) -> RunConfig:
    """The run's configuration: ``result.config``, or for a result that carries none (a
    served HTTP run) the one its own fields give."""
    if result.config is not None:
        return result.config
    speeds = None
    if result.speeds is not None and not np.all(np.asarray(result.speeds) == 1.0):
        speeds = tuple(float(v) for v in result.speeds)
    network = {}
    if result.mode == "gossip":
        network = {"topology": result.details.get("topology"),
                   "broadcast": result.details.get("broadcast", "flood")}
    return RunConfig(algorithm=result.algorithm, agents=result.agents,
                     horizon=float(result.horizon), seed=result.seed, engine=result.engine,
                     mode=result.mode, trigger=result.trigger, speeds=speeds,
                     learner=result.learner, learner_params=dict(result.learner_params),
                     **network)


def _key(config: RunConfig, **blank: Any) -> str:
    data = msgspec.structs.replace(config, **blank).to_builtins()
    return msgspec.json.encode(data, order="sorted").decode()


def group_key(result: SimulationResult) -> GroupKey:
    """What identifies a configuration: all of a run's settings except its seed."""
    return _key(config_of(result), seed=0)


def colour_key(result: SimulationResult) -> str:
    """A configuration apart from its algorithm (the trigger): figures give the
    configurations that only differ in it one colour and one line style each."""
    return _key(config_of(result), seed=0, algorithm="", label=None)


def topology_label(result: SimulationResult) -> str | None:
    """The network of a gossip run (``None`` for the central coordinator).

    The runtime's name of a named topology (``"ring"``, ``"grid 2x4"``,
    ``"erdos-renyi p=0.52"``); an edge list is ``"edges 0-1 1-2 2-3"``, or beyond 12
    edges ``"edges (24 edges, #1a2b3c4d)"``, so that different edge lists stay apart.
    """
    if result.mode != "gossip":
        return None
    topology = config_of(result).topology
    if topology is None or isinstance(topology, str):
        name = result.details.get("topology", topology)
        return None if name is None else str(name)
    pairs = sorted((min(int(u), int(v)), max(int(u), int(v))) for u, v in topology)
    if len(pairs) <= _MAX_SHOWN_EDGES:
        return "edges " + " ".join(f"{u}-{v}" for u, v in pairs)
    digest = hashlib.sha256(repr(pairs).encode()).hexdigest()[:8]
    return f"edges ({len(pairs)} edges, #{digest})"


def broadcast_label(result: SimulationResult) -> str | None:
    """How a gossip run broadcasts (``"flood"`` or ``"spanning-tree"``); ``None`` otherwise."""
    return config_of(result).broadcast if result.mode == "gossip" else None


def latency_of(result: SimulationResult) -> float:
    """The run's broadcast (central) or per-hop (gossip) latency (0: the instant pause)."""
    return float(config_of(result).latency)


def environment_label(result: SimulationResult) -> str | None:
    """The run's environment (its name in a scenario with several), if it has one."""
    environment = config_of(result).environment
    return None if environment is None else environment.label()


def speeds_label(result: SimulationResult) -> str | None:
    """The fleet's speeds and step-duration model, ``None`` for unit constant speeds.

    ``"0.5,1,1,2"`` for constant speeds, ``"lognormal σ=0.5: 0.5,1,1,2"`` for random
    durations, ``"exponential"`` for random durations at unit speeds.
    """
    speeds = None if result.speeds is None else np.asarray(result.speeds, dtype=float)
    values = None
    if speeds is not None and not np.all(speeds == 1.0):
        values = ",".join(f"{v:g}" for v in speeds)
    model = config_of(result).durations
    if model.kind == "constant":
        return values
    name = model.kind + (f" σ={model.sigma:g}" if model.kind == "lognormal" else "")
    return name if values is None else f"{name}: {values}"


def network_label(result: SimulationResult) -> str:
    """``central``, or a gossip run's topology (``ring (tree)`` with the spanning tree)."""
    if result.mode != "gossip":
        return result.mode
    name = topology_label(result) or "?"
    return f"{name} (tree)" if broadcast_label(result) == "spanning-tree" else name


def is_heterogeneous(result: SimulationResult) -> bool:
    """Whether the agents of the run have different speeds."""
    return result.speeds is not None and len(np.unique(np.asarray(result.speeds))) > 1


CONFIG_FIELDS: tuple[str, ...] = (
    "environment", "algorithm", "M", "network", "latency", "speeds", "trigger", "engine", "T",
)  # fmt: skip


def config_fields(result: SimulationResult) -> dict[str, Any]:
    """The settings that make up a run's configuration, by name (see :data:`CONFIG_FIELDS`;
    ``algorithm`` is the configuration's name: its label, or the algorithm and learner)."""
    config = config_of(result)
    return {
        "environment": environment_label(result),
        "algorithm": config.name,
        "M": result.agents,
        "network": network_label(result),
        "latency": latency_of(result),
        "speeds": speeds_label(result),
        "trigger": result.trigger,
        "engine": result.engine,
        "T": float(result.horizon),
    }


def varying_fields(results: Iterable[SimulationResult]) -> list[str]:
    """The names of :data:`CONFIG_FIELDS` whose values differ between ``results``."""
    values: dict[str, set[Any]] = {name: set() for name in CONFIG_FIELDS}
    for result in results:
        for name, value in config_fields(result).items():
            values[name].add(value)
    return [name for name in CONFIG_FIELDS if len(values[name]) > 1]


def config_label(
    result: SimulationResult,
    shown: Iterable[str],
    *,
    always: Sequence[str] = ("algorithm", "M"),
) -> str:
    """A label such as ``dist-ucrl, M=4, ring, latency 1``: the fields ``always`` and the
    fields of ``shown`` (typically :func:`varying_fields`), in :data:`CONFIG_FIELDS` order."""
    fields = config_fields(result)
    wanted = set(always) | set(shown)
    formats = {"M": "M={}", "latency": "latency {:g}", "trigger": "{} trigger"}
    parts = []
    for name in CONFIG_FIELDS:
        if name not in wanted:
            continue
        value = fields[name]
        if name == "speeds":
            parts.append("speeds 1" if value is None else f"speeds {value}")
        elif name == "T":
            parts.append(f"T={_time(value)}")
        else:
            parts.append(formats.get(name, "{}").format(value))
    return ", ".join(parts)


def per_round(result: SimulationResult) -> tuple[float | None, float | None]:
    """Messages and bytes per sync round after the initial one (``None`` without one)."""
    rounds = result.sync_rounds - 1
    if rounds < 1:
        return None, None
    return result.total_messages / rounds, result.total_bytes / rounds


def round_latency(result: SimulationResult) -> float | None:
    """Mean simulated time from a gossip round's first pause to its last delivery."""
    latency = result.details.get("round_latency")
    if latency is None or len(latency) == 0:
        return None
    return float(np.mean(latency))


def group_results(
    results: Iterable[SimulationResult],
) -> dict[GroupKey, list[SimulationResult]]:
    """Results grouped by configuration, in order of first appearance."""
    groups: dict[GroupKey, list[SimulationResult]] = {}
    for result in results:
        groups.setdefault(group_key(result), []).append(result)
    return groups


@dataclass(frozen=True)
class SummaryRow:
    """Statistics over the seeds of one configuration, at the horizon ``T``."""

    algorithm: str
    agents: int
    horizon: float
    engine: str
    mode: str
    topology: str | None
    broadcast: str | None
    seeds: int
    regret_mean: float
    regret_ci95: float | None
    pseudo_regret_mean: float
    pseudo_regret_ci95: float | None
    sync_rounds_mean: float
    sync_rounds_max: int
    theorem2_bound: float | None
    messages_mean: float
    bytes_mean: float
    messages_per_round_mean: float | None
    bytes_per_round_mean: float | None
    round_latency_mean: float | None
    trigger: str = "paper"
    latency: float = 0.0
    speeds: str | None = None
    environment: str | None = None
    learner: str = "paper"


def _mean_of(values: Iterable[float | None]) -> float | None:
    """The mean of the values that are not ``None`` (``None`` if there are none)."""
    present = [v for v in values if v is not None]
    return float(np.mean(present)) if present else None


def summarize_group(results: Sequence[SimulationResult]) -> SummaryRow:
    """One row over the seeds of a single configuration."""
    first = results[0]
    regret = mean_ci(r.average_regret[-1] for r in results)
    pseudo = mean_ci(r.average_pseudo_regret[-1] for r in results)
    rounds = [r.sync_rounds for r in results]
    rates = [per_round(r) for r in results]
    return SummaryRow(
        algorithm=config_of(first).name,
        agents=first.agents,
        horizon=float(first.horizon),
        engine=first.engine,
        mode=first.mode,
        topology=topology_label(first),
        broadcast=broadcast_label(first),
        seeds=len(results),
        regret_mean=regret[0],
        regret_ci95=regret[1],
        pseudo_regret_mean=pseudo[0],
        pseudo_regret_ci95=pseudo[1],
        sync_rounds_mean=float(np.mean(rounds)),
        sync_rounds_max=int(max(rounds)),
        theorem2_bound=first.theorem2_bound() if first.theorem2_applies else None,
        messages_mean=float(np.mean([r.total_messages for r in results])),
        bytes_mean=float(np.mean([r.total_bytes for r in results])),
        messages_per_round_mean=_mean_of(m for m, _ in rates),
        bytes_per_round_mean=_mean_of(b for _, b in rates),
        round_latency_mean=_mean_of(round_latency(r) for r in results),
        trigger=first.trigger,
        latency=latency_of(first),
        speeds=speeds_label(first),
        environment=environment_label(first),
        learner=first.learner,
    )


def summarize(results: Iterable[SimulationResult]) -> list[SummaryRow]:
    """One :class:`SummaryRow` per configuration, in order of first appearance."""
    return [summarize_group(group) for group in group_results(results).values()]


def summary_records(results: Iterable[SimulationResult]) -> list[dict[str, Any]]:
    """The summary rows as plain dictionaries (e.g. for CSV)."""
    return [asdict(row) for row in summarize(results)]


def run_record(result: SimulationResult) -> dict[str, Any]:
    """The final values of one run as a plain dictionary."""
    messages_per_round, bytes_per_round = per_round(result)
    details = result.details
    gossip = result.mode == "gossip"
    return {
        "algorithm": config_of(result).name,
        "agents": result.agents,
        "seed": result.seed,
        "horizon": float(result.horizon),
        "engine": result.engine,
        "mode": result.mode,
        "topology": topology_label(result),
        "broadcast": broadcast_label(result),
        "regret": float(result.average_regret[-1]),
        "pseudo_regret": float(result.average_pseudo_regret[-1]),
        "sync_rounds": result.sync_rounds,
        "messages": result.total_messages,
        "bytes": result.total_bytes,
        "steps": int(np.sum(result.steps)),
        "triggers": int(np.sum(result.triggers)),
        "wasted_steps": int(result.wasted_steps),
        "evi_capped": result.evi_capped,
        "optimal_gain": float(result.optimal_gain),
        "messages_per_round": messages_per_round,
        "bytes_per_round": bytes_per_round,
        "round_latency_mean": round_latency(result),
        "policies_agree": details.get("policies_agree") if gossip else None,
        "failures": len(details.get("failures", ())) if gossip else None,
        "trigger": result.trigger,
        "latency": latency_of(result),
        "speeds": speeds_label(result),
        "environment": environment_label(result),
        "learner": result.learner,
    }


def render_table(rows: Sequence[SummaryRow], title: str | None = None) -> Table:
    """A rich table of the rows: per-agent regret at T with its 95% CI, rounds, messages.

    When a row is a gossip run, the table adds its network (``central`` for the
    coordinator, else the topology, with ``(tree)`` for the spanning-tree broadcast) and
    the messages per sync round; a ``latency`` column when a row has a latency, and
    ``environment``, ``speeds`` and ``trigger`` columns when the rows differ in them.
    """
    environments = len({row.environment for row in rows}) > 1
    gossip = any(row.mode == "gossip" for row in rows)
    latency = any(row.latency for row in rows)
    speeds = len({row.speeds for row in rows}) > 1
    trigger = len({row.trigger for row in rows}) > 1
    table = Table(title=title, box=box.SIMPLE_HEAD)
    # with the network column the table may be too wide: only the network then wraps
    numbers: dict[str, Any] = {"justify": "right", "no_wrap": gossip}
    if environments:
        table.add_column("environment", overflow="fold")
    table.add_column("algorithm", no_wrap=True)
    table.add_column("M", **numbers)
    if gossip:
        table.add_column("network", overflow="fold")
    if latency:
        table.add_column("latency", **numbers)
    if speeds:
        table.add_column("speeds", overflow="fold")
    if trigger:
        table.add_column("trigger", no_wrap=True)
    table.add_column("seeds", **numbers)
    table.add_column("T", **numbers)
    table.add_column("regret/agent", **numbers)
    table.add_column("95% CI", **numbers)
    table.add_column("sync rounds", **numbers)
    table.add_column("Thm 2 bound", **numbers)
    table.add_column("messages", **numbers)
    if gossip:
        table.add_column("msgs/round", **numbers)
    for row in rows:
        network = [_network(row)] if gossip else []
        if latency:
            network.append(f"{row.latency:g}")
        if speeds:
            network.append(row.speeds or "1")
        if trigger:
            network.append(row.trigger)
        rate = row.messages_per_round_mean
        extra = [("" if rate is None else f"{rate:.1f}")] if gossip else []
        table.add_row(
            *([row.environment or ""] if environments else []),
            row.algorithm,
            str(row.agents),
            *network,
            str(row.seeds),
            _time(row.horizon),
            f"{row.regret_mean:.1f}",
            "n/a" if row.regret_ci95 is None else f"± {row.regret_ci95:.1f}",
            f"{row.sync_rounds_mean:.1f}",
            "" if row.theorem2_bound is None else f"{row.theorem2_bound:.0f}",
            f"{row.messages_mean:.0f}",
            *extra,
        )
    return table


def _network(row: SummaryRow) -> str:
    """``central``, or a gossip row's topology (``ring (tree)`` with the spanning tree)."""
    if row.mode != "gossip":
        return row.mode
    name = row.topology or "?"
    return f"{name} (tree)" if row.broadcast == "spanning-tree" else name


def _time(t: float) -> str:
    """A simulated time without a spurious exponent or decimals: ``100000``, ``2.5``."""
    return f"{t:.0f}" if float(t).is_integer() else f"{t:g}"
