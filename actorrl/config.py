"""One run's configuration: every option of :func:`actorrl.simulate`, typed and validated
in one place.

``simulate(mdp, **options)`` builds a :class:`RunConfig` from its keywords, a scenario
builds one per sweep point, and :attr:`SimulationResult.config` carries it: the sweep,
the store, the summary and the report read a run's settings from it alone. A bad value
raises :class:`~actorrl.errors.ConfigError`, naming the option's key path (``agents``,
``speeds[1]``, ``faults.crashes[0]``), the problem and the fix.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from typing import Any, TypeGuard

import msgspec
import numpy as np

from actorrl import durations
from actorrl import topology as topologies
from actorrl.envs.spec import EnvironmentSpec
from actorrl.errors import ConfigError
from actorrl.learn import registry
from actorrl.learn.evi import DEFAULT_MAX_ITER
from actorrl.learn.rules import ALGORITHM_RULES
from actorrl.runtime.network import Faults

ALGORITHMS: tuple[str, ...] = tuple(ALGORITHM_RULES)
ENGINES: tuple[str, ...] = ("reference", "actors")
TRIGGERS: tuple[str, ...] = ("paper", "speed-aware")
MODES: tuple[str, ...] = ("central", "gossip")
TRANSPORTS: tuple[str, ...] = ("queue", "http")
BROADCASTS: tuple[str, ...] = ("flood", "spanning-tree")
PAUSING: tuple[str, ...] = ("dist-ucrl", "ucrl2")
"""The algorithms with a pause broadcast (a latency delays it) and a gossip form."""
RANDOM_TOPOLOGIES: frozenset[str] = frozenset({"erdos-renyi", "random-regular"})
ACTORS = 'set engine="actors" (the asyncio actor runtime)'

Edges = tuple[tuple[int, int], ...]


class RunConfig(msgspec.Struct, frozen=True, kw_only=True, forbid_unknown_fields=True):
    """Everything that defines one run besides its MDP (see :func:`actorrl.simulate` for
    each option's meaning). ``environment`` names the MDP of a sweep's run (``None`` for
    a direct ``simulate`` call) and ``label`` the configuration in tables, figures and
    stores (``None``: :attr:`name` is derived from the algorithm and the learner).

    Build it with keywords and call :meth:`checked`, which validates every option and
    returns the normalised configuration (numbers as floats, learner parameters with
    their defaults). ``topology`` is a name, an edge list ``((u, v), ...)`` or an
    :class:`actorrl.topology.Topology`.
    """

    algorithm: str = "dist-ucrl"
    agents: int = 1
    horizon: float = 10_000.0
    seed: int = 0
    engine: str = "reference"
    speeds: tuple[float, ...] | durations.DurationModel | None = None
    latency: float = 0.0
    mode: str = "central"
    topology: str | Edges | None = None
    transport: str = "queue"
    period: int | None = None
    trigger: str = "paper"
    broadcast: str = "flood"
    faults: Faults | None = None
    checkpoints: int = 200
    max_evi_iterations: int = DEFAULT_MAX_ITER
    learner: str = "paper"
    learner_params: dict[str, float] = msgspec.field(default_factory=dict)
    environment: EnvironmentSpec | None = None
    label: str | None = None

    def checked(self) -> RunConfig:
        """This configuration validated and normalised (:class:`ConfigError` if bad)."""
        return check(self)

    @property
    def durations(self) -> durations.DurationModel:
        """The step-duration model of ``speeds``."""
        if isinstance(self.speeds, durations.DurationModel):
            return self.speeds
        return durations.constant(self.speeds)

    def graph(self) -> topologies.Topology:
        """The gossip network (``topology`` resolved for ``agents`` peers and ``seed``)."""
        return topologies.resolve(self.topology, self.agents, self.seed)

    @property
    def name(self) -> str:
        """The configuration's name in tables and figures: ``label``, else the algorithm,
        with the learner in brackets unless it is the default ``paper`` one
        (``dist-ucrl[kl]``) and ``*`` when its parameters are not the defaults."""
        if self.label is not None:
            return self.label
        if self.learner == "paper" and not self.learner_params:
            return self.algorithm
        try:
            default = registry.get(self.learner).resolve()
        except ValueError:  # a plugin's learner that is not loaded here
            default = {}
        tuned = "*" if self.learner_params and self.learner_params != default else ""
        return f"{self.algorithm}[{self.learner}{tuned}]"

    def to_builtins(self) -> dict[str, Any]:
        """The configuration as JSON-ready data (a :class:`Topology` as its edge list)."""
        config = self
        if isinstance(self.topology, topologies.Topology):
            config = msgspec.structs.replace(self, topology=self.topology.edges)
        return msgspec.to_builtins(config)

    @classmethod
    def from_builtins(cls, data: dict[str, Any]) -> RunConfig:
        """The configuration :meth:`to_builtins` gave (not validated: a stored run's
        learner may be a plugin's that is not loaded here)."""
        return msgspec.convert(data, cls)


# -- validation ------------------------------------------------------------------------------


def check(config: RunConfig) -> RunConfig:
    """``config`` validated and normalised; raises :class:`ConfigError` naming the key."""
    c = config
    for key, allowed in (("algorithm", ALGORITHMS), ("engine", ENGINES), ("mode", MODES),
                         ("transport", TRANSPORTS), ("trigger", TRIGGERS)):
        _choice(key, getattr(c, key), allowed)
    c = msgspec.structs.replace(
        c,
        agents=_positive_int("agents", c.agents),
        seed=_seed(c.seed),
        horizon=_time("horizon", c.horizon, minimum=1.0),
        latency=_time("latency", c.latency),
        checkpoints=_positive_int("checkpoints", c.checkpoints),
        max_evi_iterations=_positive_int("max_evi_iterations", c.max_evi_iterations),
        learner_params=_learner_params(c.learner, c.learner_params),
        speeds=_speeds(c.speeds),
    )
    if c.label is not None and (not isinstance(c.label, str) or not c.label.strip()):
        raise ConfigError("label", f"must be a non-empty string, got {c.label!r}")
    if c.algorithm == "ucrl2" and c.agents != 1:
        raise ConfigError("agents", f"algorithm 'ucrl2' runs exactly 1 agent, got {c.agents}; "
                                    "use 'mod-ucrl2' or 'dist-ucrl' for several agents")
    if c.algorithm == "periodic":
        if c.period is None:
            raise ConfigError("period", "required by algorithm 'periodic': the number of "
                                        "steps between syncs, e.g. period=1000")
        c = msgspec.structs.replace(c, period=_positive_int("period", c.period))
    elif c.period is not None:
        raise ConfigError("period", f"only used by algorithm 'periodic', not "
                                    f"{c.algorithm!r}; leave it out")
    if c.trigger == "speed-aware" and c.algorithm != "dist-ucrl":
        raise ConfigError("trigger", f"trigger 'speed-aware' is a variant of 'dist-ucrl', "
                                     f"not {c.algorithm!r}; use trigger=\"paper\"")
    if c.mode == "gossip":
        c = _check_gossip(c)
    else:
        _check_central(c)
    if c.engine == "reference":
        _check_lockstep(c)
    speeds = c.durations.speeds
    if speeds is not None and len(speeds) != c.agents:
        raise ConfigError(
            "agents", f"speeds lists {len(speeds)} speeds (one per agent), got {c.agents} "
                      f"agent{'' if c.agents == 1 else 's'}; give one speed per agent, or "
                      "leave speeds out (all speeds 1)")
    if c.latency and c.algorithm not in PAUSING:
        raise ConfigError("latency", f"delays dist-UCRL's pause broadcast, but "
                                     f"{c.algorithm!r} has no pause: set latency=0")
    return c


def _check_central(c: RunConfig) -> None:
    for key, value, unset in (("topology", c.topology, None), ("broadcast", c.broadcast, "flood"),
                              ("faults", c.faults, None)):
        if value != unset:
            raise ConfigError(key, f"only used by mode 'gossip', got mode {c.mode!r}; "
                                   'set mode="gossip" or leave it out')
    if c.transport == "http" and c.engine != "actors":
        raise ConfigError("transport", "transport 'http' carries the actor runtime, got "
                                       f"engine {c.engine!r}; {ACTORS}")


def _check_gossip(c: RunConfig) -> RunConfig:
    """Gossip mode: the engine, the algorithm, the network and its faults."""
    if c.engine != "actors":
        raise ConfigError("engine", "mode 'gossip' runs on the asyncio actor runtime, got "
                                    f"engine {c.engine!r}; set engine=\"actors\"")
    if c.transport != "queue":
        raise ConfigError("transport", "simulated gossip runs its peers on a simulated network "
                                       "(transport 'queue'); over HTTP, run peer processes "
                                       "(actorrl peer)")
    if c.algorithm not in PAUSING:
        raise ConfigError("algorithm", f"mode 'gossip' runs dist-UCRL, got {c.algorithm!r}; "
                                       f"allowed: {', '.join(PAUSING)} (run the others with "
                                       'mode="central")')
    if c.trigger != "paper":
        raise ConfigError("trigger", f"mode 'gossip' runs the paper's trigger only, got "
                                     f"{c.trigger!r}; use trigger=\"paper\"")
    _choice("broadcast", c.broadcast, BROADCASTS)
    if c.faults is not None and not isinstance(c.faults, Faults):
        raise ConfigError("faults", f"must be an actorrl.Faults, got {c.faults!r}")
    c = msgspec.structs.replace(c, topology=_topology(c.topology, c.agents))
    where = c.topology if isinstance(c.topology, str) else "the edge list"
    if c.topology in RANDOM_TOPOLOGIES:
        where += f" (seed {c.seed})"
    try:
        graph = c.graph()
    except ValueError as exc:
        raise ConfigError("topology", f"with {c.agents} agents: {exc}") from None
    if c.faults is not None:
        _check_crashes(c.faults, c.agents, c.broadcast, graph, where)
    return c


def _topology(value: Any, agents: int) -> Any:
    """A topology name, or an edge list as a tuple of ``(u, v)`` pairs over the agents."""
    if value is None or isinstance(value, topologies.Topology):
        return value
    if isinstance(value, str):
        if value not in topologies.NAMES:
            raise ConfigError("topology", f"unknown topology {value!r}; allowed: "
                                          f"{', '.join(topologies.NAMES)}, or an edge list "
                                          "[[u, v], ...]")
        return value
    if not isinstance(value, Sequence | np.ndarray) or len(value) == 0:
        raise ConfigError("topology", "must be a name, an edge list [[u, v], ...] or an "
                                      f"actorrl.topology.Topology; got {value!r}")
    edges = []
    for j, edge in enumerate(value):
        pair = list(edge) if isinstance(edge, Sequence | np.ndarray) else [edge]
        if len(pair) != 2 or not all(_is_int(v) and int(v) >= 0 for v in pair):
            shown = "[" + ", ".join(map(_shown, pair)) + "]"
            raise ConfigError(f"topology[{j}]", "an edge is a pair [u, v] of peer indices "
                                                f"(integers >= 0), got {shown}")
        edges.append((int(pair[0]), int(pair[1])))
    peers = 1 + max(max(edge) for edge in edges)
    if peers != agents:
        raise ConfigError("topology", f"the edge list connects peers 0..{peers - 1} ({peers} "
                                      f"peers), but agents is {agents}; an edge list must "
                                      f"connect exactly the peers 0..{agents - 1}")
    return tuple(edges)


def _check_crashes(faults: Faults, agents: int, broadcast: str,
                   graph: topologies.Topology, where: str) -> None:
    crashed = {peer for peer, _ in faults.crashes}
    if not crashed:
        return
    for k, (peer, _) in enumerate(faults.crashes):
        if peer >= agents:
            raise ConfigError(f"faults.crashes[{k}]", f"names peer {peer}, but agents is "
                                                      f"{agents} (peers 0..{agents - 1})")
    if broadcast != "flood":
        raise ConfigError("faults.crashes", 'crash faults need broadcast="flood" (a spanning '
                                            "tree would have to be rebuilt around the dead "
                                            f"peer), got broadcast={broadcast!r}")
    if len(crashed) >= agents:
        raise ConfigError("faults.crashes", f"stops every one of the {agents} peers: leave at "
                                            "least one alive")
    parts = graph.components_without(crashed)
    if len(parts) > 1:
        raise ConfigError(
            "faults.crashes", f"on {where} with {agents} agents the peers left after the "
                              f"crashes {sorted(crashed)} would not be connected: components "
                              f"{'; '.join(map(str, parts))}; crash other peers or add edges")


def _check_lockstep(c: RunConfig) -> None:
    """The reference engine: unit constant speeds, the instant pause, the paper's trigger."""
    engine = f"engine {c.engine!r}"
    model = c.durations
    if model.kind != "constant":
        raise ConfigError("speeds.kind", f"{engine} steps every agent at constant speed 1, got "
                                         f"model {model.kind!r}; {ACTORS} for random step "
                                         "durations")
    for i, value in enumerate(model.speeds or ()):
        if value != 1:
            raise ConfigError(f"speeds[{i}]", f"{engine} steps every agent at speed 1, got "
                                              f"{value}; {ACTORS} for other speeds")
    if c.latency:
        raise ConfigError("latency", f"{engine} models the instant pause (latency 0), got "
                                     f"{c.latency:g}; {ACTORS} for a broadcast latency")
    if c.trigger != "paper":
        raise ConfigError("trigger", f"{engine} runs the paper's trigger only, got "
                                     f"{c.trigger!r}; {ACTORS}")


def _speeds(value: Any) -> tuple[float, ...] | durations.DurationModel | None:
    """``None``, a duration model or a tuple of per-agent speeds (each checked)."""
    if value is None or isinstance(value, durations.DurationModel):
        return value
    if isinstance(value, Sequence | np.ndarray) and not isinstance(value, str):
        return durations.constant(list(value)).speeds
    raise ConfigError("speeds", "must be None, a list of per-agent speeds or a duration model "
                                f"(actorrl.durations.lognormal(...)); got {value!r}")


def _learner_params(learner: Any, params: Any) -> dict[str, float]:
    try:
        found = registry.get(learner)
    except ValueError as exc:
        raise ConfigError("learner", str(exc)) from None
    if params is not None and not isinstance(params, dict):
        raise ConfigError("learner_params", f"must be a table of numbers, got {params!r}")
    try:
        return found.resolve(params)
    except ValueError as exc:
        raise ConfigError("learner_params", str(exc)) from None


def _choice(key: str, value: object, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise ConfigError(key, f"unknown {key} {value!r}; allowed: {', '.join(allowed)}")


def _is_int(value: object) -> TypeGuard[numbers.Integral]:
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def _positive_int(key: str, value: object) -> int:
    if not _is_int(value) or value < 1:
        raise ConfigError(key, f"must be a positive integer, got {value!r}")
    return int(value)


def _seed(value: object) -> int:
    if not _is_int(value) or not 0 <= int(value) < 2**63:
        raise ConfigError("seed", f"must be an integer in [0, 2**63), got {value!r}")
    return int(value)


def _time(key: str, value: object, minimum: float = 0.0) -> float:
    if (isinstance(value, bool) or not isinstance(value, numbers.Real)
            or not (math.isfinite(value) and float(value) >= minimum)):
        raise ConfigError(key, f"must be a finite number >= {minimum:g} (simulated time), "
                               f"got {value!r}")
    return float(value)


def _shown(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return f'"{value}"' if isinstance(value, str) else repr(value)
