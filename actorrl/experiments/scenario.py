"""Scenario files: a TOML description of a sweep, decoded and validated.

A scenario names one environment and the axes of a sweep (algorithms x agents x seeds)::

    name = "riverswim6"
    description = "RiverSwim with 6 states (paper Section 7)"

    [environment]
    kind = "riverswim"     # riverswim | gridworld | garnet; other keys are constructor arguments
    n_states = 6

    [run]
    algorithms = ["dist-ucrl", "mod-ucrl2"]
    agents = [1, 4, 16]    # default [1]
    seeds = 5              # seeds 0..4, or an explicit list such as [3, 7]; default 1
    horizon = 100000       # simulated time T
    engine = "reference"   # "reference" (default) | "actors" (asyncio actor runtime)
    period = 1000          # steps between syncs; required by (and only used by) "periodic"
    checkpoints = 200      # regret is recorded at this many evenly spaced times (optional)

    [output]
    dir = "results/riverswim6"   # default results/<name>

The actors engine also takes heterogeneous speeds, a broadcast latency and a trigger::

    [run]
    engine = "actors"
    agents = [3]           # with per-agent speeds, every count must equal their number
    latency = 0.5          # simulated time; default 0 (the instant pause); a list such as
                           # [0, 1, 10] adds a sweep axis
    trigger = "paper"      # "paper" (default) | "speed-aware" (dist-ucrl only)
    speeds = [1.0, 2.0, 0.5]   # constant speeds; or a [run.speeds] table instead:

    [run.speeds]
    model = "lognormal"    # constant | exponential | lognormal (mean step duration 1/v)
    sigma = 0.5            # lognormal only, default 0.5
    values = [1.0, 2.0, 0.5]   # per-agent speeds; default all 1

Gossip mode (peer-to-peer dist-UCRL with no coordinator) runs on the actors engine; the
topology is a name, an explicit edge list, or an array of names and edge lists that adds
a sweep axis (algorithms x agents x topologies x seeds)::

    [run]
    engine = "actors"
    mode = "gossip"        # "central" (default) | "gossip"
    topology = ["ring", "grid", [[0, 1], [1, 2], [2, 3], [3, 0]]]   # default "complete"
    broadcast = "flood"    # "flood" (default) | "spanning-tree"
    latency = 0.5          # per hop in gossip mode

    [run.faults]           # seeded network faults (actorrl.Faults); default: none
    loss = 0.05
    duplicate = 0.0
    jitter = 0.5
    retransmit_after = 1.0
    seed = 0
    crashes = [[2, 800.0]] # [peer, simulated time]: needs broadcast = "flood"
    peer_timeout = 10.0

Every problem is reported as a :class:`ScenarioError` naming the file, the key path
(``run.agents[1]``), what is wrong and, where it helps, the allowed values. Loading a
scenario builds its environment once (to check the parameters) and writes nothing.
"""

from __future__ import annotations

import dataclasses
import inspect
import math
import re
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import msgspec

from actorrl import durations
from actorrl import topology as topologies
from actorrl.runtime.gossip import BROADCASTS, FLOOD
from actorrl.runtime.network import Faults
from actorrl.simulate import ALGORITHMS, ENGINES, MODES, TRIGGERS

ENVIRONMENTS: tuple[str, ...] = ("riverswim", "gridworld", "garnet")
SINGLE_AGENT: frozenset[str] = frozenset({"ucrl2"})
SPEED_MODELS: tuple[str, ...] = tuple(durations.KINDS)
LOCKSTEP_ENGINES: frozenset[str] = frozenset({"reference"})
SPEED_AWARE_ALGORITHMS: frozenset[str] = frozenset({"dist-ucrl"})
DEFAULT_SIGMA: float = inspect.signature(durations.lognormal).parameters["sigma"].default
GOSSIP = "gossip"
GOSSIP_ENGINE = "actors"
GOSSIP_ALGORITHMS: tuple[str, ...] = ("dist-ucrl", "ucrl2")
DEFAULT_TOPOLOGY = "complete"
TOPOLOGIES: tuple[str, ...] = topologies.NAMES
RANDOM_TOPOLOGIES: frozenset[str] = frozenset({"erdos-renyi", "random-regular"})
_FAULT_DEFAULTS: dict[str, Any] = {f.name: f.default for f in dataclasses.fields(Faults)}

Edges = tuple[tuple[int, int], ...]
TopologySpec = str | Edges
"""One topology of a sweep: a name of :data:`actorrl.topology.NAMES` or an edge list."""


class ScenarioError(ValueError):
    """An invalid scenario: the message names the file, the key path and the problem."""

    def __init__(self, source: str, path: str, problem: str) -> None:
        self.source = source
        self.path = path
        self.problem = problem
        where = f"{source}: {path}: " if path else f"{source}: "
        super().__init__(where + problem)


class EnvironmentSpec(msgspec.Struct, frozen=True):
    """An environment constructor of :mod:`actorrl.envs` and its keyword arguments."""

    kind: str
    params: dict[str, Any] = msgspec.field(default_factory=dict)

    def constructor(self) -> Callable[..., Any]:
        """The ``actorrl.envs`` function that builds this environment."""
        from actorrl import envs

        return getattr(envs, self.kind)

    def build(self) -> Any:
        """Build the MDP (a fresh ``TabularMDP``)."""
        return self.constructor()(**self.params)

    def label(self) -> str:
        """A short description such as ``riverswim(n_states=6)``."""
        args = ", ".join(f"{k}={v!r}" for k, v in self.params.items())
        return f"{self.kind}({args})"


class SpeedsTable(msgspec.Struct, frozen=True, forbid_unknown_fields=True, kw_only=True):
    """The ``[run.speeds]`` table: a step-duration model of :mod:`actorrl.durations`.

    ``model`` is required (it is optional here only so that its absence is reported with
    the allowed values); ``sigma`` is lognormal's (filled in with its default at load
    time); ``values`` are the per-agent speeds (``None``: every agent has speed 1).
    """

    model: str | None = None
    sigma: float | None = None
    values: tuple[float, ...] | None = None

    def duration_model(self) -> durations.DurationModel:
        """The ``actorrl.durations`` model this table describes."""
        if self.model == "lognormal":
            sigma = DEFAULT_SIGMA if self.sigma is None else self.sigma
            return durations.lognormal(sigma, self.values)
        if self.model == "exponential":
            return durations.exponential(self.values)
        if self.model == "constant":
            return durations.constant(self.values)
        raise ValueError(f"unknown speed model {self.model!r}; allowed: {', '.join(SPEED_MODELS)}")


class FaultsTable(msgspec.Struct, frozen=True, forbid_unknown_fields=True, kw_only=True):
    """The ``[run.faults]`` table: the seeded network faults of gossip mode.

    The keys and defaults are those of :class:`actorrl.Faults`; ``crashes`` lists
    ``[peer, time]`` pairs.
    """

    loss: float = _FAULT_DEFAULTS["loss"]
    duplicate: float = _FAULT_DEFAULTS["duplicate"]
    jitter: float = _FAULT_DEFAULTS["jitter"]
    retransmit_after: float | None = _FAULT_DEFAULTS["retransmit_after"]
    seed: int = _FAULT_DEFAULTS["seed"]
    crashes: tuple[tuple[int, float], ...] = _FAULT_DEFAULTS["crashes"]
    peer_timeout: float = _FAULT_DEFAULTS["peer_timeout"]

    def to_faults(self) -> Faults:
        """The :class:`actorrl.Faults` this table describes."""
        return Faults(**msgspec.structs.asdict(self))


class RunConfig(msgspec.Struct, frozen=True, forbid_unknown_fields=True, kw_only=True):
    """The ``[run]`` table: the axes of the sweep and the settings shared by every run.

    ``latency`` is a number or a list of numbers (a sweep axis, see
    :attr:`latency_values`). ``topology`` is kept as written but normalised to tuples: a
    name, an edge list ``((u, v), ...)`` or a tuple of those (a sweep axis); see
    :attr:`topology_values`.
    ``topology`` and ``broadcast`` are filled in (``"complete"``, ``"flood"``) at load
    time in gossip mode and stay ``None`` in central mode.
    """

    algorithms: tuple[str, ...]
    horizon: int | float
    agents: tuple[int, ...] = (1,)
    seeds: int | tuple[int, ...] = 1
    engine: str = "reference"
    speeds: tuple[float, ...] | SpeedsTable | None = None
    latency: float | tuple[float, ...] = 0.0
    trigger: str = "paper"
    period: int | None = None
    checkpoints: int | None = None
    mode: str = "central"
    topology: str | tuple[Any, ...] | None = None
    broadcast: str | None = None
    faults: FaultsTable | None = None

    @property
    def seed_values(self) -> tuple[int, ...]:
        """The seeds to run: ``0..N-1`` when ``seeds`` is a count, else the list itself."""
        if isinstance(self.seeds, int):
            return tuple(range(self.seeds))
        return self.seeds

    @property
    def latency_values(self) -> tuple[float, ...]:
        """The latencies to sweep over: ``latency`` itself, or the list given."""
        if isinstance(self.latency, tuple):
            return self.latency
        return (self.latency,)

    @property
    def speed_values(self) -> tuple[float, ...] | None:
        """The per-agent speeds given (a list or the table's ``values``), else ``None``."""
        if isinstance(self.speeds, SpeedsTable):
            return self.speeds.values
        return self.speeds

    def speeds_argument(self) -> tuple[float, ...] | durations.DurationModel | None:
        """``actorrl.simulate``'s ``speeds`` argument: ``None``, a tuple or a duration model."""
        if isinstance(self.speeds, SpeedsTable):
            return self.speeds.duration_model()
        return self.speeds

    @property
    def topology_values(self) -> tuple[TopologySpec | None, ...]:
        """The topologies to sweep over: ``(None,)`` in central mode, else one or more
        names or edge lists (``"complete"`` when none is given)."""
        if self.mode != GOSSIP:
            return (None,)
        if self.topology is None:
            return (DEFAULT_TOPOLOGY,)
        return tuple(spec for spec, _ in _topology_entries(self.topology, "<run>"))

    def faults_argument(self) -> Faults | None:
        """``actorrl.simulate``'s ``faults`` argument: an :class:`actorrl.Faults` or ``None``."""
        return None if self.faults is None else self.faults.to_faults()


class OutputConfig(msgspec.Struct, frozen=True, forbid_unknown_fields=True, kw_only=True):
    """The ``[output]`` table."""

    dir: str | None = None


class _ScenarioFile(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    """The top level of a scenario file, as written."""

    environment: dict[str, Any]
    run: RunConfig
    name: str | None = None
    description: str = ""
    output: OutputConfig = msgspec.field(default_factory=OutputConfig)


_TABLES: dict[str, type[msgspec.Struct]] = {
    "": _ScenarioFile,
    "run": RunConfig,
    "run.speeds": SpeedsTable,
    "run.faults": FaultsTable,
    "output": OutputConfig,
}


class Scenario(msgspec.Struct, frozen=True, kw_only=True):
    """A validated scenario: what to run and where to write the results."""

    name: str
    environment: EnvironmentSpec
    run: RunConfig
    out_dir: str
    description: str = ""
    source: str = "<scenario>"

    def with_overrides(
        self,
        *,
        seeds: int | None = None,
        horizon: float | None = None,
        out_dir: str | Path | None = None,
    ) -> Scenario:
        """A copy with command-line overrides applied, validated like the file itself."""
        run = self.run
        if seeds is not None:
            run = msgspec.structs.replace(run, seeds=seeds)
        if horizon is not None:
            run = msgspec.structs.replace(run, horizon=_as_number(horizon))
        _check_run(run, self.source)
        out = self.out_dir if out_dir is None else str(out_dir)
        return msgspec.structs.replace(self, run=run, out_dir=out)

    def to_dict(self) -> dict[str, Any]:
        """The scenario in its file layout (all defaults filled in), e.g. for provenance."""
        return {
            "name": self.name,
            "description": self.description,
            "environment": {"kind": self.environment.kind, **self.environment.params},
            "run": msgspec.to_builtins(self.run),
            "output": {"dir": self.out_dir},
        }


def load(path: str | Path) -> Scenario:
    """Read and validate a scenario file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise ScenarioError(str(path), "", f"cannot read scenario file: {reason}") from None
    return loads(text, source=str(path), default_name=path.stem)


def loads(text: str, *, source: str = "<scenario>", default_name: str = "scenario") -> Scenario:
    """Validate a scenario given as TOML text; ``source`` names it in error messages."""
    try:
        raw = msgspec.toml.decode(text, type=_ScenarioFile)
    except msgspec.ValidationError as exc:
        raise _translate(exc, source) from None
    except msgspec.DecodeError as exc:
        raise ScenarioError(source, "", f"invalid TOML: {exc}") from None
    name = default_name if raw.name is None else raw.name
    if not name.strip():
        raise ScenarioError(source, "name", "must not be empty")
    environment = _check_environment(raw.environment, source)
    run = msgspec.structs.replace(raw.run, horizon=_as_number(raw.run.horizon))
    if run.topology is not None:
        run = msgspec.structs.replace(run, topology=_normalize_topology(run.topology))
    _check_run(run, source)
    run = _fill_defaults(run)
    out_dir = raw.output.dir if raw.output.dir is not None else f"results/{name}"
    if not out_dir.strip():
        raise ScenarioError(source, "output.dir", "must not be empty")
    return Scenario(
        name=name,
        description=raw.description,
        environment=environment,
        run=run,
        out_dir=out_dir,
        source=source,
    )


# -- translation of msgspec's messages -----------------------------------------------------

_MSGSPEC_ERROR = re.compile(r"^(?P<what>.*?)(?: - at `\$(?P<path>[^`]*)`)?$")
_UNKNOWN = re.compile(r"Object contains unknown field `(?P<key>[^`]*)`")
_MISSING = re.compile(r"Object missing required field `(?P<key>[^`]*)`")
_EXPECTED = re.compile(r"Expected `(?P<want>[^`]*)`, got `(?P<got>[^`]*)`")
_LENGTH = re.compile(r"Expected `array` of length (?P<want>\d+), got (?P<got>\d+)")
_PAIRS = {"run.faults.crashes": "[peer, time]"}
_TOML_TYPES = {"object": "table", "array": "array", "null": None, "str": "string"}


def _translate(exc: msgspec.ValidationError, source: str) -> ScenarioError:
    """Rewrite a msgspec validation message as a ``ScenarioError`` with a key path."""
    match = _MSGSPEC_ERROR.match(str(exc))
    what = match["what"] if match else str(exc)
    table = (match["path"] or "").lstrip(".") if match else ""
    if unknown := _UNKNOWN.match(what):
        key = unknown["key"]
        return ScenarioError(
            source, _join(table, key), f"unknown key; allowed: {_allowed_keys(table)}"
        )
    if missing := _MISSING.match(what):
        return ScenarioError(source, _join(table, missing["key"]), "missing required key")
    if length := _LENGTH.match(what):
        shape = _PAIRS.get(re.sub(r"\[\d+\]$", "", table))
        hint = f" {shape}" if shape else ""
        return ScenarioError(
            source,
            table,
            f"expected an array of {length['want']} values{hint}, got {length['got']}",
        )
    if expected := _EXPECTED.match(what):
        want = " or ".join(_toml_types(expected["want"]))
        got = _toml_types(expected["got"])[0]
        return ScenarioError(source, table, f"expected {want}, got {got}")
    return ScenarioError(source, table, what)


def _toml_types(spec: str) -> list[str]:
    names = (t.strip() for t in spec.split("|"))
    return [_TOML_TYPES.get(n, n) for n in names if _TOML_TYPES.get(n, n) is not None]


def _allowed_keys(table: str) -> str:
    struct = _TABLES.get(table)
    if struct is None:
        return "?"
    return ", ".join(f.encode_name for f in msgspec.structs.fields(struct))


def _join(table: str, key: str) -> str:
    return f"{table}.{key}" if table else key


# -- semantic checks -----------------------------------------------------------------------


def _check_environment(table: dict[str, Any], source: str) -> EnvironmentSpec:
    """Check ``[environment]`` and build it once so that bad parameters fail at load time."""
    if "kind" not in table:
        raise ScenarioError(
            source, "environment.kind", f"missing required key; allowed: {', '.join(ENVIRONMENTS)}"
        )
    kind = table["kind"]
    if kind not in ENVIRONMENTS:
        raise ScenarioError(
            source,
            "environment.kind",
            f"unknown environment {kind!r}; allowed: {', '.join(ENVIRONMENTS)}",
        )
    spec = EnvironmentSpec(kind, {k: v for k, v in table.items() if k != "kind"})
    constructor = spec.constructor()
    _check_parameters(constructor, spec, source)
    try:
        spec.build()
    except (ValueError, TypeError) as exc:
        raise ScenarioError(source, "environment", f"{kind}: {exc}") from None
    return spec


def _check_parameters(constructor: Callable[..., Any], spec: EnvironmentSpec, source: str) -> None:
    """Unknown and missing constructor arguments, named by their key."""
    params = [
        p
        for p in inspect.signature(constructor).parameters.values()
        if p.kind is not inspect.Parameter.VAR_POSITIONAL
    ]
    if not any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params):
        names = [p.name for p in params]
        for key in spec.params:
            if key not in names:
                allowed = ", ".join(["kind", *names])
                raise ScenarioError(
                    source,
                    f"environment.{key}",
                    f"unknown parameter of {spec.kind}; allowed: {allowed}",
                )
    for p in params:
        required = p.default is inspect.Parameter.empty and p.kind is not p.VAR_KEYWORD
        if required and p.name not in spec.params:
            raise ScenarioError(
                source, f"environment.{p.name}", f"missing required parameter of {spec.kind}"
            )


def _check_run(run: RunConfig, source: str) -> None:
    """Check the values of ``[run]`` (their types were checked by msgspec)."""
    _check_choices(run.algorithms, "run.algorithms", "algorithm", ALGORITHMS, source)
    _check_positive_list(run.agents, "run.agents", source)
    _check_seeds(run.seeds, source)
    if not (math.isfinite(run.horizon) and run.horizon >= 1):
        raise ScenarioError(
            source, "run.horizon", f"must be a number >= 1 (simulated time), got {run.horizon}"
        )
    if run.engine not in ENGINES:
        raise ScenarioError(
            source, "run.engine", f"unknown engine {run.engine!r}; allowed: {', '.join(ENGINES)}"
        )
    if run.mode not in MODES:
        raise ScenarioError(
            source, "run.mode", f"unknown mode {run.mode!r}; allowed: {', '.join(MODES)}"
        )
    _check_speeds(run.speeds, source)
    _check_latency(run.latency, source)
    if run.trigger not in TRIGGERS:
        raise ScenarioError(
            source,
            "run.trigger",
            f"unknown trigger {run.trigger!r}; allowed: {', '.join(TRIGGERS)}",
        )
    if run.period is not None and run.period < 1:
        raise ScenarioError(source, "run.period", f"must be >= 1 (steps), got {run.period}")
    if run.checkpoints is not None and run.checkpoints < 2:
        raise ScenarioError(source, "run.checkpoints", f"must be >= 2, got {run.checkpoints}")
    if "periodic" in run.algorithms and run.period is None:
        raise ScenarioError(source, "run.period", "required by algorithm 'periodic'")
    for algorithm in SINGLE_AGENT.intersection(run.algorithms):
        for i, m in enumerate(run.agents):
            if m != 1:
                raise ScenarioError(
                    source,
                    f"run.agents[{i}]",
                    f"algorithm {algorithm!r} runs exactly 1 agent, got {m}; "
                    "use 'mod-ucrl2' or 'dist-ucrl' for several agents",
                )
    if run.trigger == "speed-aware":
        for i, algorithm in enumerate(run.algorithms):
            if algorithm not in SPEED_AWARE_ALGORITHMS:
                raise ScenarioError(
                    source,
                    "run.trigger",
                    f"trigger 'speed-aware' is a variant of "
                    f"{', '.join(map(repr, sorted(SPEED_AWARE_ALGORITHMS)))}, but "
                    f'run.algorithms[{i}] is {algorithm!r}; use trigger = "paper" '
                    "or drop that algorithm",
                )
    _check_network(run, source)
    if run.engine in LOCKSTEP_ENGINES:
        _check_lockstep(run, source)
    _check_speed_count(run, source)
    without_pause = [a for a in run.algorithms if a not in ("dist-ucrl", "ucrl2")]
    for path, latency in _latency_entries(run.latency):
        if latency and without_pause:
            raise ScenarioError(
                source,
                path,
                f"delays dist-UCRL's pause broadcast, but {without_pause[0]!r} has no pause: "
                "put it in a scenario with latency = 0",
            )


def _latency_entries(latency: float | tuple[float, ...]) -> list[tuple[str, float]]:
    """``run.latency`` as (key path, value) pairs: one for a number, one per list entry."""
    if isinstance(latency, tuple):
        return [(f"run.latency[{i}]", value) for i, value in enumerate(latency)]
    return [("run.latency", latency)]


def _check_latency(latency: float | tuple[float, ...], source: str) -> None:
    """A latency, or a non-empty list of distinct latencies, each finite and >= 0."""
    if isinstance(latency, tuple) and not latency:
        raise ScenarioError(
            source, "run.latency", "must not be empty: give a number or a list such as [0, 1]"
        )
    for path, value in _latency_entries(latency):
        if not (math.isfinite(value) and value >= 0):
            raise ScenarioError(
                source, path, f"must be a finite number >= 0 (simulated time), got {value}"
            )
    if isinstance(latency, tuple):
        _check_unique(latency, "run.latency", source)


def _check_speeds(speeds: tuple[float, ...] | SpeedsTable | None, source: str) -> None:
    """Per-agent speeds are positive; a ``[run.speeds]`` table names a known model."""
    if speeds is None:
        return
    if not isinstance(speeds, SpeedsTable):
        _check_speed_list(speeds, "run.speeds", source)
        return
    models = ", ".join(SPEED_MODELS)
    if speeds.model is None:
        raise ScenarioError(source, "run.speeds.model", f"missing required key; allowed: {models}")
    if speeds.model not in SPEED_MODELS:
        raise ScenarioError(
            source, "run.speeds.model", f"unknown model {speeds.model!r}; allowed: {models}"
        )
    if speeds.sigma is not None:
        if speeds.model != "lognormal":
            raise ScenarioError(
                source,
                "run.speeds.sigma",
                f"only used by model 'lognormal', not {speeds.model!r}; remove it",
            )
        if not (math.isfinite(speeds.sigma) and speeds.sigma > 0):
            raise ScenarioError(
                source,
                "run.speeds.sigma",
                f"must be a finite number > 0 (log-standard-deviation), got {speeds.sigma}",
            )
    if speeds.values is not None:
        _check_speed_list(speeds.values, "run.speeds.values", source)


def _check_speed_list(values: Sequence[float], path: str, source: str) -> None:
    if not values:
        raise ScenarioError(source, path, "must not be empty: give one speed per agent")
    for i, value in enumerate(values):
        if not (math.isfinite(value) and value > 0):
            raise ScenarioError(
                source, f"{path}[{i}]", f"must be a finite number > 0 (a speed), got {value}"
            )


def _check_lockstep(run: RunConfig, source: str) -> None:
    """The reference engine: unit constant speeds, the instant pause, the paper's trigger."""
    use_actors = 'set engine = "actors" (the asyncio actor runtime)'
    engine = f"engine {run.engine!r}"
    if isinstance(run.speeds, SpeedsTable) and run.speeds.model != "constant":
        raise ScenarioError(
            source,
            "run.speeds.model",
            f"{engine} steps every agent at constant speed 1, got model "
            f"{run.speeds.model!r}; {use_actors} for random step durations",
        )
    path = "run.speeds.values" if isinstance(run.speeds, SpeedsTable) else "run.speeds"
    for i, value in enumerate(run.speed_values or ()):
        if value != 1:
            raise ScenarioError(
                source,
                f"{path}[{i}]",
                f"{engine} steps every agent at speed 1, got {value}; "
                f"{use_actors} for other speeds",
            )
    for key, latency in _latency_entries(run.latency):
        if latency != 0:
            raise ScenarioError(
                source,
                key,
                f"{engine} models the instant pause (latency 0), got {latency}; "
                f"{use_actors} for a broadcast latency",
            )
    if run.trigger != "paper":
        raise ScenarioError(
            source,
            "run.trigger",
            f"{engine} runs the paper's trigger only, got {run.trigger!r}; {use_actors}",
        )


def _check_speed_count(run: RunConfig, source: str) -> None:
    """Per-agent speeds fix the number of agents: every ``run.agents`` entry must match."""
    values = run.speed_values
    if values is None:
        return
    path = "run.speeds.values" if isinstance(run.speeds, SpeedsTable) else "run.speeds"
    for i, m in enumerate(run.agents):
        if m != len(values):
            raise ScenarioError(
                source,
                f"run.agents[{i}]",
                f"{path} lists {len(values)} speeds (one per agent), got {m} "
                f"agent{'' if m == 1 else 's'}; every agent count must be {len(values)}, "
                f"or drop {path} (all speeds 1)",
            )


def _fill_defaults(run: RunConfig) -> RunConfig:
    """The resolved ``[run]``: lognormal's default ``sigma``, and in gossip mode the default
    topology and broadcast, written out."""
    speeds = run.speeds
    if isinstance(speeds, SpeedsTable) and speeds.model == "lognormal" and speeds.sigma is None:
        speeds = msgspec.structs.replace(speeds, sigma=DEFAULT_SIGMA)
        run = msgspec.structs.replace(run, speeds=speeds)
    if run.mode == GOSSIP:
        run = msgspec.structs.replace(
            run,
            topology=DEFAULT_TOPOLOGY if run.topology is None else run.topology,
            broadcast=FLOOD if run.broadcast is None else run.broadcast,
        )
    return run


# -- gossip mode: topology, broadcast, faults ----------------------------------------------

_EDGE_HINT = "an edge list is an array of [u, v] peer pairs, e.g. [[0, 1], [1, 2]]"


def _normalize_topology(value: Any) -> Any:
    """Arrays as tuples, all the way down (the decoded TOML has lists)."""
    if isinstance(value, list | tuple):
        return tuple(_normalize_topology(v) for v in value)
    return value


def _is_edge_list(value: Any) -> bool:
    """An array of arrays of scalars (the shape of ``[[0, 1], [1, 2]]``, entries unchecked)."""
    return (
        isinstance(value, tuple | list)
        and bool(value)
        and all(
            isinstance(e, tuple | list) and not any(isinstance(v, tuple | list) for v in e)
            for e in value
        )
    )


def _topology_entries(value: Any, source: str) -> list[tuple[TopologySpec, str]]:
    """The topologies ``run.topology`` names, each with its key path; shapes checked.

    A string is one name; an array of ``[u, v]`` pairs is one edge list; any other array
    is a sweep whose entries are names or edge lists.
    """
    if isinstance(value, str) or _is_edge_list(value):
        entries = [(value, "run.topology")]
    elif not value:
        raise ScenarioError(
            source,
            "run.topology",
            f"must not be empty; give a name ({', '.join(TOPOLOGIES)}), an edge list or "
            "an array of them",
        )
    else:
        entries = [(v, f"run.topology[{i}]") for i, v in enumerate(value)]
    out = [(_topology_entry(v, path, source), path) for v, path in entries]
    _check_unique([spec for spec, _ in out], "run.topology", source)
    return out


def _topology_entry(value: Any, path: str, source: str) -> TopologySpec:
    if isinstance(value, str):
        if value not in TOPOLOGIES:
            raise ScenarioError(
                source,
                path,
                f"unknown topology {value!r}; allowed: {', '.join(TOPOLOGIES)}, "
                "or an edge list [[u, v], ...]",
            )
        return value
    if not _is_edge_list(value):
        raise ScenarioError(source, path, f"expected a topology name or an edge list; {_EDGE_HINT}")
    edges = []
    for j, edge in enumerate(value):
        ok = len(edge) == 2 and all(
            isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in edge
        )
        if not ok:
            shown = "[" + ", ".join(map(_toml_value, edge)) + "]"
            raise ScenarioError(
                source,
                f"{path}[{j}]",
                f"an edge is a pair [u, v] of peer indices (integers >= 0), got {shown}",
            )
        edges.append((int(edge[0]), int(edge[1])))
    return tuple(edges)


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    return repr(value)


def _check_network(run: RunConfig, source: str) -> None:
    """Gossip mode and its settings: the engine, algorithms, topology, broadcast, faults."""
    if run.mode != GOSSIP:
        for key, value in (
            ("topology", run.topology),
            ("broadcast", run.broadcast),
            ("faults", run.faults),
        ):
            if value is not None:
                raise ScenarioError(
                    source,
                    f"run.{key}",
                    f"only used by mode 'gossip', got mode {run.mode!r}; "
                    'set mode = "gossip" or remove it',
                )
        return
    if run.engine != GOSSIP_ENGINE:
        raise ScenarioError(
            source,
            "run.engine",
            f"mode 'gossip' runs on the asyncio actor runtime, got engine {run.engine!r}; "
            f'set engine = "{GOSSIP_ENGINE}"',
        )
    for i, algorithm in enumerate(run.algorithms):
        if algorithm not in GOSSIP_ALGORITHMS:
            raise ScenarioError(
                source,
                f"run.algorithms[{i}]",
                f"mode 'gossip' runs dist-UCRL, got {algorithm!r}; allowed: "
                f"{', '.join(GOSSIP_ALGORITHMS)} (put the others in a scenario with "
                'mode = "central")',
            )
    if run.trigger != "paper":
        raise ScenarioError(
            source,
            "run.trigger",
            f"mode 'gossip' runs the paper's trigger only, got {run.trigger!r}; "
            'use trigger = "paper"',
        )
    broadcast = FLOOD if run.broadcast is None else run.broadcast
    if broadcast not in BROADCASTS:
        raise ScenarioError(
            source,
            "run.broadcast",
            f"unknown broadcast {broadcast!r}; allowed: {', '.join(BROADCASTS)}",
        )
    entries = (
        [(DEFAULT_TOPOLOGY, "run.topology")]
        if run.topology is None
        else _topology_entries(run.topology, source)
    )
    crashed: set[int] = set()
    if run.faults is not None:
        crashed = _check_faults(run.faults, run.agents, source)
        if crashed and broadcast != FLOOD:
            raise ScenarioError(
                source,
                "run.faults.crashes",
                f'crash faults need broadcast = "{FLOOD}" (a spanning tree would have to '
                f"be rebuilt around the dead peer), got run.broadcast = {broadcast!r}",
            )
    for spec, path in entries:
        for i, m in enumerate(run.agents):
            if not isinstance(spec, str):
                peers = 1 + max(max(edge) for edge in spec)
                if peers != m:
                    raise ScenarioError(
                        source,
                        path,
                        f"the edge list connects peers 0..{peers - 1} ({peers} peers), but "
                        f"run.agents[{i}] is {m}; every agent count must be {peers}",
                    )
            seeds = run.seed_values if spec in RANDOM_TOPOLOGIES else (0,)
            for seed in seeds:
                try:
                    graph = topologies.resolve(spec, m, seed)
                except ValueError as exc:
                    raise ScenarioError(source, path, f"with {m} agents: {exc}") from None
                _check_survivors(graph, crashed, spec, m, seed, source)


def _check_survivors(
    graph: topologies.Topology,
    crashed: set[int],
    spec: TopologySpec,
    agents: int,
    seed: int,
    source: str,
) -> None:
    """The peers left after the crashes must stay connected (as ``simulate`` demands)."""
    if not crashed:
        return
    parts = graph.components_without(crashed)
    if len(parts) > 1:
        name = spec if isinstance(spec, str) else "the edge list"
        drawn = f" (seed {seed})" if spec in RANDOM_TOPOLOGIES else ""
        raise ScenarioError(
            source,
            "run.faults.crashes",
            f"on {name}{drawn} with {agents} agents the peers left after the crashes "
            f"{sorted(crashed)} would not be connected: components "
            f"{'; '.join(map(str, parts))}; crash other peers or add edges",
        )


def _check_faults(faults: FaultsTable, agents: Sequence[int], source: str) -> set[int]:
    """The ``[run.faults]`` values, as :class:`actorrl.Faults` checks them; the crashed peers."""
    for key in ("loss", "duplicate"):
        value = getattr(faults, key)
        if not 0.0 <= value < 1.0:
            raise ScenarioError(
                source, f"run.faults.{key}", f"must be a probability in [0, 1), got {value}"
            )
    if not (math.isfinite(faults.jitter) and faults.jitter >= 0):
        raise ScenarioError(
            source,
            "run.faults.jitter",
            f"must be a finite number >= 0 (simulated time), got {faults.jitter}",
        )
    for key in ("retransmit_after", "peer_timeout"):
        value = getattr(faults, key)
        if value is None:  # retransmit_after: actorrl.Faults picks a round trip
            continue
        if not (math.isfinite(value) and value > 0):
            raise ScenarioError(
                source,
                f"run.faults.{key}",
                f"must be a finite number > 0 (simulated time), got {value}",
            )
    if faults.seed < 0:
        raise ScenarioError(source, "run.faults.seed", f"must be >= 0, got {faults.seed}")
    crashed: set[int] = set()
    for k, (peer, time) in enumerate(faults.crashes):
        path = f"run.faults.crashes[{k}]"
        if peer < 0:
            raise ScenarioError(source, path, f"the peer must be >= 0, got {peer}")
        if not (math.isfinite(time) and time >= 0):
            raise ScenarioError(
                source, path, f"the time must be a finite number >= 0 (simulated), got {time}"
            )
        if peer in crashed:
            raise ScenarioError(source, path, f"peer {peer} crashes twice; a peer crashes once")
        crashed.add(peer)
        for i, m in enumerate(agents):
            if peer >= m:
                raise ScenarioError(
                    source,
                    path,
                    f"names peer {peer}, but run.agents[{i}] is {m} (peers 0..{m - 1})",
                )
    for i, m in enumerate(agents):
        if crashed and len(crashed) >= m:
            raise ScenarioError(
                source,
                "run.faults.crashes",
                f"stops every one of the {m} peers of run.agents[{i}]: leave at least one alive",
            )
    try:
        faults.to_faults()
    except ValueError as exc:  # anything actorrl.Faults checks beyond the above
        raise ScenarioError(source, "run.faults", str(exc)) from None
    return crashed


def _check_choices(
    values: Sequence[str], path: str, what: str, allowed: Sequence[str], source: str
) -> None:
    if not values:
        raise ScenarioError(source, path, f"must not be empty; allowed: {', '.join(allowed)}")
    for i, value in enumerate(values):
        if value not in allowed:
            raise ScenarioError(
                source, f"{path}[{i}]", f"unknown {what} {value!r}; allowed: {', '.join(allowed)}"
            )
    _check_unique(values, path, source)


def _check_positive_list(values: Sequence[int], path: str, source: str) -> None:
    if not values:
        raise ScenarioError(source, path, "must not be empty")
    for i, value in enumerate(values):
        if value < 1:
            raise ScenarioError(source, f"{path}[{i}]", f"must be >= 1, got {value}")
    _check_unique(values, path, source)


def _check_seeds(seeds: int | tuple[int, ...], source: str) -> None:
    if isinstance(seeds, int):
        if seeds < 1:
            raise ScenarioError(
                source, "run.seeds", f"the number of seeds must be >= 1, got {seeds}"
            )
        return
    if not seeds:
        raise ScenarioError(source, "run.seeds", "must not be empty")
    for i, seed in enumerate(seeds):
        if seed < 0:
            raise ScenarioError(source, f"run.seeds[{i}]", f"must be >= 0, got {seed}")
    _check_unique(seeds, "run.seeds", source)


def _check_unique(values: Sequence[Any], path: str, source: str) -> None:
    seen: set[Any] = set()
    for i, value in enumerate(values):
        if value in seen:
            raise ScenarioError(source, f"{path}[{i}]", f"duplicate value {value!r}")
        seen.add(value)


def _as_number(value: float) -> int | float:
    """``2000.0`` becomes ``2000``: integral horizons stay integers."""
    if isinstance(value, float) and value.is_integer():
        return int(value)
    return value
