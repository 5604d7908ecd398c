"""Scenario files: a TOML description of a sweep, decoded and validated.

A scenario names one environment (or several, a sweep axis) and the axes of a sweep
(environments x algorithms x agents x topologies x latencies x seeds)::

    name = "riverswim6"
    description = "RiverSwim with 6 states (paper Section 7)"
    plugins = ["my_learner.py"]   # optional: learner plug-ins, paths relative to this file

    [environment]
    kind = "riverswim"     # riverswim | gridworld | garnet | arrays | gymnasium
    n_states = 6           # other keys are the constructor's arguments

    [run]
    algorithms = ["dist-ucrl", {algorithm = "dist-ucrl", learner = "kl", label = "dist-KL",
                                params = {delta = 0.05}}]
    agents = [1, 4, 16]    # default [1]
    seeds = 5              # seeds 0..4, or an explicit list such as [3, 7]; default 1
    horizon = 100000       # simulated time T

Every other ``[run]`` key is the :class:`~actorrl.config.RunConfig` option of the same
name shared by every run (``engine``, ``speeds`` or a ``[run.speeds]`` table, ``latency``
(a list adds a sweep axis), ``trigger``, ``period``, ``checkpoints``, ``mode``,
``topology`` (a list of names and edge lists adds a sweep axis), ``broadcast``, a
``[run.faults]`` table, ``transport``, ``max_evi_iterations``); docs/scenarios.md has
the whole format.

Loading a scenario executes its plug-ins, builds each environment once and builds and
validates the :class:`~actorrl.config.RunConfig` of every sweep point, so that every
problem is reported before anything runs, as a :class:`ScenarioError` naming the file,
the key path (``run.agents[1]``), what is wrong and, where it helps, the allowed values.
Loading writes nothing.
"""

from __future__ import annotations

import inspect
import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import msgspec

from actorrl import durations
from actorrl import topology as topologies
from actorrl.config import RunConfig
from actorrl.envs.spec import KINDS, EnvironmentSpec
from actorrl.errors import ConfigError
from actorrl.experiments import plugins as plugin_files
from actorrl.runtime.network import Faults

ENVIRONMENTS: tuple[str, ...] = KINDS
SPEED_MODELS: tuple[str, ...] = tuple(durations.KINDS)
DEFAULT_SIGMA: float = inspect.signature(durations.lognormal).parameters["sigma"].default
GOSSIP = "gossip"
DEFAULT_TOPOLOGY = "complete"
TOPOLOGIES: tuple[str, ...] = topologies.NAMES
_FAULT_DEFAULTS: dict[str, Any] = {f.name: f.default for f in fields(Faults)}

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
        sigma = DEFAULT_SIGMA if self.sigma is None else self.sigma
        return durations.DurationModel(
            str(self.model), self.values, sigma if self.model == "lognormal" else 0.0
        )


class FaultsTable(msgspec.Struct, frozen=True, forbid_unknown_fields=True, kw_only=True):
    """The ``[run.faults]`` table: the keys and defaults of :class:`actorrl.Faults`
    (``crashes`` lists ``[peer, time]`` pairs)."""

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


class AlgorithmEntry(msgspec.Struct, frozen=True, forbid_unknown_fields=True, kw_only=True):
    """An entry of ``run.algorithms`` that names a learner: the algorithm (its trigger),
    a registered learner with its parameters, and the label of its rows (default: the
    algorithm with the learner in brackets, ``dist-ucrl[kl]``)."""

    algorithm: str
    learner: str = "paper"
    params: dict[str, float] = msgspec.field(default_factory=dict)
    label: str | None = None


class RunTable(msgspec.Struct, frozen=True, forbid_unknown_fields=True, kw_only=True):
    """The ``[run]`` table: the axes of the sweep and the options shared by every run.

    ``latency`` is a number or a list of numbers (a sweep axis, see
    :attr:`latency_values`). ``topology`` is kept as written but normalised to tuples: a
    name, an edge list ``((u, v), ...)`` or a tuple of those (a sweep axis); see
    :attr:`topology_values`. ``topology`` and ``broadcast`` are filled in (``"complete"``,
    ``"flood"``) at load time in gossip mode and stay ``None`` in central mode.
    """

    algorithms: tuple[str | AlgorithmEntry, ...]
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
    transport: str | None = None
    max_evi_iterations: int | None = None

    @property
    def seed_values(self) -> tuple[int, ...]:
        """The seeds to run: ``0..N-1`` when ``seeds`` is a count, else the list itself."""
        if isinstance(self.seeds, int):
            return tuple(range(self.seeds))
        return self.seeds

    @property
    def latency_values(self) -> tuple[float, ...]:
        """The latencies to sweep over: ``latency`` itself, or the list given."""
        return self.latency if isinstance(self.latency, tuple) else (self.latency,)

    @property
    def speed_values(self) -> tuple[float, ...] | None:
        """The per-agent speeds given (a list or the table's ``values``), else ``None``."""
        return self.speeds.values if isinstance(self.speeds, SpeedsTable) else self.speeds

    def speeds_argument(self) -> tuple[float, ...] | durations.DurationModel | None:
        """The runs' ``speeds`` option: ``None``, a tuple or a duration model."""
        if isinstance(self.speeds, SpeedsTable):
            return self.speeds.duration_model()
        return self.speeds

    @property
    def topology_values(self) -> tuple[TopologySpec | None, ...]:
        """The topologies to sweep over: ``(None,)`` in central mode, else one or more
        names or edge lists (``"complete"`` when none is given)."""
        return tuple(spec for spec, _ in _topology_entries(self, "<run>"))

    def faults_argument(self) -> Faults | None:
        """The runs' ``faults`` option: an :class:`actorrl.Faults` or ``None``."""
        return None if self.faults is None else self.faults.to_faults()


_PER_POINT = frozenset({"agents", "latency", "topology", "speeds", "faults", "period"})
_SHARED: tuple[str, ...] = tuple(
    f.name for f in msgspec.structs.fields(RunTable)
    if f.name in {g.name for g in msgspec.structs.fields(RunConfig)} and f.name not in _PER_POINT
)
"""The ``[run]`` keys passed as they are to every run's configuration (unset: its
default); a new run option only needs its key here, in :class:`RunTable`."""


class OutputConfig(msgspec.Struct, frozen=True, forbid_unknown_fields=True, kw_only=True):
    """The ``[output]`` table."""

    dir: str | None = None


class _ScenarioFile(msgspec.Struct, forbid_unknown_fields=True, kw_only=True):
    """The top level of a scenario file, as written."""

    environment: dict[str, Any] | None = None
    environments: tuple[dict[str, Any], ...] | None = None
    run: RunTable
    name: str | None = None
    description: str = ""
    plugins: tuple[str, ...] = ()
    output: OutputConfig = msgspec.field(default_factory=OutputConfig)


_TABLES: dict[str, type[msgspec.Struct]] = {
    "": _ScenarioFile,
    "run": RunTable,
    "run.algorithms": AlgorithmEntry,
    "run.speeds": SpeedsTable,
    "run.faults": FaultsTable,
    "output": OutputConfig,
}


class Scenario(msgspec.Struct, frozen=True, kw_only=True):
    """A validated scenario: what to run (``runs``, one validated
    :class:`~actorrl.config.RunConfig` per sweep point) and where to write the results."""

    name: str
    environments: tuple[EnvironmentSpec, ...]
    run: RunTable
    out_dir: str
    description: str = ""
    source: str = "<scenario>"
    plugins: tuple[str, ...] = ()
    """The plug-in files, as absolute paths (loaded)."""
    runs: tuple[RunConfig, ...] = ()

    @property
    def environment(self) -> EnvironmentSpec:
        """The scenario's environment (the first of several)."""
        return self.environments[0]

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
        out = self.out_dir if out_dir is None else str(out_dir)
        return _with_runs(msgspec.structs.replace(self, run=run, out_dir=out))

    def to_dict(self) -> dict[str, Any]:
        """The scenario in its file layout (all defaults filled in), e.g. for provenance."""
        data: dict[str, Any] = {"name": self.name, "description": self.description}
        if self.plugins:
            data["plugins"] = list(self.plugins)
        tables = [{**({"name": e.name} if e.name else {}), "kind": e.kind, **e.params}
                  for e in self.environments]
        if len(tables) == 1 and self.environment.name is None:
            data["environment"] = tables[0]
        else:
            data["environments"] = tables
        data["run"] = msgspec.to_builtins(self.run)
        data["output"] = {"dir": self.out_dir}
        return data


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
    """Validate a scenario given as TOML text; ``source`` names it in error messages, and
    relative paths (``plugins``, an ``arrays`` file) are relative to its directory."""
    try:
        raw = msgspec.toml.decode(text, type=_ScenarioFile)
    except msgspec.ValidationError as exc:
        raise _translate(exc, source) from None
    except msgspec.DecodeError as exc:
        raise ScenarioError(source, "", f"invalid TOML: {exc}") from None
    base = Path(source).parent if not source.startswith("<") else Path.cwd()
    name = default_name if raw.name is None else raw.name
    if not name.strip():
        raise ScenarioError(source, "name", "must not be empty")
    out_dir = raw.output.dir if raw.output.dir is not None else f"results/{name}"
    if not out_dir.strip():
        raise ScenarioError(source, "output.dir", "must not be empty")
    run = msgspec.structs.replace(raw.run, horizon=_as_number(raw.run.horizon))
    if run.topology is not None:
        run = msgspec.structs.replace(run, topology=_normalize_topology(run.topology))
    return _with_runs(Scenario(
        name=name,
        environments=_environments(raw, base, source),
        run=_fill_defaults(run),
        out_dir=out_dir,
        description=raw.description,
        source=source,
        plugins=_load_plugins(raw.plugins, base, source),
    ))


# -- plug-ins and environments --------------------------------------------------------------


def _load_plugins(paths: Sequence[str], base: Path, source: str) -> tuple[str, ...]:
    """The plug-in files as absolute paths, each executed once in this process."""
    out = []
    for i, given in enumerate(paths):
        path = (base / given).resolve()
        if not path.is_file():
            raise ScenarioError(source, f"plugins[{i}]", f"no such file: {path} (paths are "
                                                         "relative to the scenario file)")
        try:
            plugin_files.load([str(path)])
        except Exception as exc:  # a plug-in's own error, shown with its type
            raise ScenarioError(source, f"plugins[{i}]", f"{path} failed: "
                                                         f"{type(exc).__name__}: {exc}") from None
        out.append(str(path))
    return tuple(out)


def _environments(raw: _ScenarioFile, base: Path, source: str) -> tuple[EnvironmentSpec, ...]:
    """``[environment]`` or the named ``[[environments]]``, each built once to check it."""
    if (raw.environment is None) == (raw.environments is None):
        raise ScenarioError(source, "environment", "give one [environment] table or an array "
                                                   "of named [[environments]] tables, not "
                                                   f"{'both' if raw.environment else 'neither'}")
    if raw.environment is not None:
        return (_environment(raw.environment, "environment", None, base, source),)
    if not raw.environments:
        raise ScenarioError(source, "environments", "must not be empty")
    specs: list[EnvironmentSpec] = []
    for e, table in enumerate(raw.environments):
        path = f"environments[{e}]"
        name = table.get("name")
        if not isinstance(name, str) or not name.strip():
            raise ScenarioError(source, f"{path}.name", "every [[environments]] table needs a "
                                                        "name (a non-empty string) for its rows")
        if name in (s.name for s in specs):
            raise ScenarioError(source, f"{path}.name", f"duplicate value {name!r}")
        rest = {k: v for k, v in table.items() if k != "name"}
        specs.append(_environment(rest, path, name, base, source))
    return tuple(specs)


def _environment(table: dict[str, Any], path: str, name: str | None, base: Path,
                 source: str) -> EnvironmentSpec:
    if "kind" not in table:
        raise ScenarioError(source, f"{path}.kind",
                            f"missing required key; allowed: {', '.join(ENVIRONMENTS)}")
    params = {k: v for k, v in table.items() if k != "kind"}
    if table["kind"] == "arrays" and isinstance(params.get("file"), str):
        params["file"] = str((base / params["file"]).resolve())
    spec = EnvironmentSpec(table["kind"], params, name)
    try:
        spec.checked()
    except ConfigError as exc:
        raise ScenarioError(source, path + exc.key.removeprefix("environment"),
                            exc.problem) from None
    return spec


# -- the sweep points ------------------------------------------------------------------------


@dataclass(frozen=True)
class _Point:
    """Where one sweep point's values come from in the file (to name bad keys)."""

    environment: str
    index: int
    algorithm: str
    entry: bool
    agents: str
    topology: str
    latency: str
    seed: str


def _with_runs(scenario: Scenario) -> Scenario:
    """``scenario`` with the validated configuration of every sweep point."""
    source, run = scenario.source, scenario.run
    _check_axes(run, source)
    runs: list[RunConfig] = []
    names: dict[str, int] = {}
    for point, options in _points(scenario):
        try:
            config = RunConfig(**options).checked()
        except ConfigError as exc:
            raise ScenarioError(source, _key_path(exc.key, point, run), exc.problem) from None
        if names.setdefault(config.name, point.index) != point.index:
            raise ScenarioError(source, point.algorithm,
                                f"names its rows {config.name!r} like run.algorithms"
                                f"[{names[config.name]}]; give each entry a unique label")
        runs.append(config)
    return msgspec.structs.replace(scenario, runs=tuple(runs))


def _points(scenario: Scenario) -> Iterator[tuple[_Point, dict[str, Any]]]:
    """Every sweep point: environments x algorithms x agents x topologies x latencies x
    seeds, with the options of its run."""
    run = scenario.run
    seeds = run.seed_values
    if isinstance(run.latency, tuple):
        latencies = [(v, f"run.latency[{i}]") for i, v in enumerate(run.latency)]
    else:
        latencies = [(run.latency, "run.latency")]
    shared = {k: getattr(run, k) for k in _SHARED if getattr(run, k) is not None}
    several = len(scenario.environments) > 1 or scenario.environment.name is not None
    for e, environment in enumerate(scenario.environments):
        env_path = f"environments[{e}]" if several else "environment"
        for i, entry in enumerate(run.algorithms):
            learner = entry if isinstance(entry, AlgorithmEntry) else AlgorithmEntry(
                algorithm=entry)
            for j, agents in enumerate(run.agents):
                for topology, topology_path in _topology_entries(run, scenario.source):
                    for latency, latency_path in latencies:
                        for s, seed in enumerate(seeds):
                            seed_path = "run.seeds" if isinstance(run.seeds, int) else (
                                f"run.seeds[{s}]")
                            point = _Point(env_path, i, f"run.algorithms[{i}]",
                                           isinstance(entry, AlgorithmEntry),
                                           f"run.agents[{j}]", topology_path, latency_path,
                                           seed_path)
                            yield point, {
                                **shared, "environment": environment,
                                "algorithm": learner.algorithm, "learner": learner.learner,
                                "learner_params": learner.params, "label": learner.label,
                                "agents": agents, "seed": seed, "latency": latency,
                                "topology": topology,
                                "period": run.period if learner.algorithm == "periodic"
                                else None,
                                "speeds": _options(run.speeds, point, run, scenario.source),
                                "faults": _options(run.faults, point, run, scenario.source),
                            }


def _options(table: Any, point: _Point, run: RunTable, source: str) -> Any:
    """A ``[run.speeds]`` / ``[run.faults]`` table as its option value."""
    try:
        if isinstance(table, SpeedsTable):
            return table.duration_model()
        if isinstance(table, FaultsTable):
            return table.to_faults()
    except ConfigError as exc:
        raise ScenarioError(source, _key_path(exc.key, point, run), exc.problem) from None
    return table


def _key_path(key: str, point: _Point, run: RunTable) -> str:
    """The scenario key path of a :class:`RunConfig` option's ``key`` at ``point``."""
    match = re.fullmatch(r"([a-z_]+)(.*)", key)
    if match is None:
        return key
    field, rest = match.groups()
    table = isinstance(run.speeds, SpeedsTable)
    if field == "environment":
        return point.environment + rest
    if field in ("algorithm", "learner", "label"):
        return f"{point.algorithm}.{field}" if point.entry else point.algorithm
    if field == "learner_params":
        return f"{point.algorithm}.params{rest}" if point.entry else point.algorithm
    if field == "speeds" and table:
        return {".kind": "run.speeds.model", ".sigma": "run.speeds.sigma"}.get(
            rest, "run.speeds.values" + rest)
    paths = {"agents": point.agents, "topology": point.topology, "latency": point.latency,
             "seed": point.seed}
    return paths.get(field, f"run.{field}") + rest


# -- checks of the file's own structure -----------------------------------------------------


def _check_axes(run: RunTable, source: str) -> None:
    """What a sweep point cannot see: empty or repeated axes, keys of another mode."""
    if not run.algorithms:
        raise ScenarioError(source, "run.algorithms", "must not be empty; allowed: "
                                                      "dist-ucrl, ucrl2, mod-ucrl2, periodic")
    if not run.agents:
        raise ScenarioError(source, "run.agents", "must not be empty")
    _check_unique(run.agents, "run.agents", source)
    if isinstance(run.seeds, int):
        if run.seeds < 1:
            raise ScenarioError(source, "run.seeds",
                                f"the number of seeds must be >= 1, got {run.seeds}")
    elif not run.seeds:
        raise ScenarioError(source, "run.seeds", "must not be empty")
    else:
        _check_unique(run.seeds, "run.seeds", source)
    if isinstance(run.latency, tuple):
        if not run.latency:
            raise ScenarioError(source, "run.latency",
                                "must not be empty: give a number or a list such as [0, 1]")
        _check_unique(run.latency, "run.latency", source)
    if run.period is not None and not any(
            (e.algorithm if isinstance(e, AlgorithmEntry) else e) == "periodic"
            for e in run.algorithms):
        raise ScenarioError(source, "run.period", "only used by algorithm 'periodic'; "
                                                  "remove it or add that algorithm")
    if isinstance(run.speeds, SpeedsTable):
        models = ", ".join(SPEED_MODELS)
        if run.speeds.model is None:
            raise ScenarioError(source, "run.speeds.model",
                                f"missing required key; allowed: {models}")
        if run.speeds.sigma is not None and run.speeds.model != "lognormal":
            raise ScenarioError(source, "run.speeds.sigma", f"only used by model 'lognormal', "
                                                            f"not {run.speeds.model!r}; remove it")
    if run.mode != GOSSIP:
        for key in ("topology", "broadcast", "faults"):
            if getattr(run, key) is not None:
                raise ScenarioError(source, f"run.{key}",
                                    f"only used by mode 'gossip', got mode {run.mode!r}; "
                                    'set mode = "gossip" or remove it')


def _fill_defaults(run: RunTable) -> RunTable:
    """The resolved ``[run]``: lognormal's default ``sigma``, and in gossip mode the default
    topology and broadcast, written out."""
    speeds = run.speeds
    if isinstance(speeds, SpeedsTable) and speeds.model == "lognormal" and speeds.sigma is None:
        run = msgspec.structs.replace(run, speeds=msgspec.structs.replace(speeds,
                                                                          sigma=DEFAULT_SIGMA))
    if run.mode == GOSSIP:
        run = msgspec.structs.replace(
            run,
            topology=DEFAULT_TOPOLOGY if run.topology is None else run.topology,
            broadcast="flood" if run.broadcast is None else run.broadcast,
        )
    return run


_EDGE_HINT = "an edge list is an array of [u, v] peer pairs, e.g. [[0, 1], [1, 2]]"


def _normalize_topology(value: Any) -> Any:
    """Arrays as tuples, all the way down (the decoded TOML has lists)."""
    if isinstance(value, list | tuple):
        return tuple(_normalize_topology(v) for v in value)
    return value


def _is_edge_list(value: Any) -> bool:
    """An array of arrays of scalars (the shape of ``[[0, 1], [1, 2]]``, entries unchecked)."""
    return isinstance(value, tuple | list) and bool(value) and all(
        isinstance(e, tuple | list) and not any(isinstance(v, tuple | list) for v in e)
        for e in value
    )


def _topology_entries(run: RunTable, source: str) -> list[tuple[Any, str]]:
    """The topologies of the sweep, each with its key path (``(None, "run.topology")`` in
    central mode): a string is one name, an array of ``[u, v]`` pairs one edge list, any
    other array a sweep of names and edge lists."""
    value = run.topology
    if run.mode != GOSSIP:
        return [(None, "run.topology")]
    if value is None:
        return [(DEFAULT_TOPOLOGY, "run.topology")]
    if isinstance(value, str) or _is_edge_list(value):
        entries = [(value, "run.topology")]
    elif not value:
        raise ScenarioError(source, "run.topology", f"must not be empty; give a name "
                                                    f"({', '.join(TOPOLOGIES)}), an edge list "
                                                    "or an array of them")
    else:
        entries = [(v, f"run.topology[{i}]") for i, v in enumerate(value)]
    for v, path in entries:
        if not isinstance(v, str) and not _is_edge_list(v):
            raise ScenarioError(source, path,
                                f"expected a topology name or an edge list; {_EDGE_HINT}")
    _check_unique([v for v, _ in entries], "run.topology", source)
    return entries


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
    types = (_TOML_TYPES.get(n, n) for n in names)
    return [t for t in types if t is not None]


def _allowed_keys(table: str) -> str:
    struct = _TABLES.get(re.sub(r"\[\d+\]", "", table))
    if struct is None:
        return "?"
    return ", ".join(f.encode_name for f in msgspec.structs.fields(struct))


def _join(table: str, key: str) -> str:
    return f"{table}.{key}" if table else key
