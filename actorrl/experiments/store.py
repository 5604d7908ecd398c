"""The results store of a sweep: one SQLite file, ``DIR/results.sqlite``.

It holds the resolved scenario of the sweep and one row per *finished* run, keyed by
:func:`run_key`, a hash of the run's settings (its :class:`~actorrl.config.RunConfig` as
canonical JSON). A row holds the whole :class:`~actorrl.result.SimulationResult`
(every field, ``config``, ``details``, ``messages``, ``bytes`` and ``control_messages``
included; arrays as ``.npy`` bytes inside msgpack), so a result read back equals the one
written, array dtypes and shapes included. Rows written before results carried their
configuration get it back from the row's settings.

Every run is written in its own transaction as soon as it finishes, in WAL mode: a
sweep killed at any moment leaves the rows of the runs that finished, each whole, and
nothing else. Re-running the sweep skips them.

A store belongs to one scenario. Binding another scenario to it (different
``[environment]`` or ``[run]`` settings) raises :class:`StoreError`; only the seeds may
change (``--seeds 10`` after ``--seeds 5`` runs the 5 new seeds only). The name, the
description and the output directory are not part of a scenario's identity.
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime
import hashlib
import io
import sqlite3
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import msgspec
import numpy as np

from actorrl.config import RunConfig
from actorrl.experiments.scenario import Scenario
from actorrl.experiments.sweep import describe
from actorrl.result import SimulationResult

STORE_NAME = "results.sqlite"
"""The store's file name inside an output directory."""

FORMAT = 1
"""Version of the store's layout and of its result encoding."""

KEY_VERSION = "actorrl-run-1"
"""Prefix hashed with every run's settings: changing it changes every run key."""

_SCHEMA = (
    "CREATE TABLE IF NOT EXISTS meta (name TEXT PRIMARY KEY, value TEXT NOT NULL)",
    "CREATE TABLE IF NOT EXISTS runs (key TEXT PRIMARY KEY, spec TEXT NOT NULL, "
    "label TEXT NOT NULL, result BLOB NOT NULL, finished_at TEXT NOT NULL)",
)

_RESULT_FIELDS = {f.name for f in dataclasses.fields(SimulationResult)}


class StoreError(ValueError):
    """A store that cannot be used: missing, not a store, or another scenario's."""


# -- run keys ------------------------------------------------------------------------------


KEY_FIELDS: tuple[str, ...] = (
    "environment", "algorithm", "agents", "seed", "horizon", "engine", "period",
    "checkpoints", "speeds", "latency", "trigger", "mode", "topology", "broadcast", "faults",
)  # fmt: skip
"""The options always in a run's key; the others only when they differ from their
default (so that every run keeps the key it had before those options existed)."""

_DEFAULTS = RunConfig().to_builtins()
_DEFAULT_CHECKPOINTS = _DEFAULTS["checkpoints"]


def canonical_spec(config: RunConfig) -> str:
    """The run's settings as canonical JSON: sorted keys, no spaces, numbers normalised
    (``horizon`` and ``latency`` as floats, so ``2000`` and ``2000.0`` are the same run).

    The fields of :data:`KEY_FIELDS` and the other options that differ from their
    default; the default ``checkpoints`` is written ``null`` and an unnamed environment
    has no ``name``, as in the keys of stores written before.
    """
    data = {k: v for k, v in config.to_builtins().items()
            if k in KEY_FIELDS or v != _DEFAULTS[k]}
    data["horizon"] = float(data["horizon"])
    data["latency"] = float(data["latency"])
    if data["checkpoints"] == _DEFAULT_CHECKPOINTS:
        data["checkpoints"] = None
    if data["environment"] is not None and data["environment"].get("name") is None:
        data["environment"].pop("name", None)
    return msgspec.json.encode(data, order="sorted").decode()


def run_key(config: RunConfig) -> str:
    """A stable key of the run: 32 hex digits of the SHA-256 of its canonical JSON."""
    text = f"{KEY_VERSION}\n{canonical_spec(config)}"
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def spec_from_json(text: str) -> RunConfig:
    """The :class:`~actorrl.config.RunConfig` of a canonical JSON (as stored in a row's
    ``spec``; a row of an older store lists a ``period`` for every algorithm, which only
    ``periodic`` uses)."""
    data = msgspec.json.decode(text)
    if data.get("checkpoints") is None:
        data.pop("checkpoints", None)
    if data.get("algorithm") != "periodic":
        data["period"] = None
    return RunConfig.from_builtins(data)


# -- results as bytes ----------------------------------------------------------------------

_NDARRAY, _NUMPY_SCALAR, _TUPLE, _KEYED, _CONFIG = 1, 2, 3, 4, 5


def _npy(array: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    np.save(buffer, array, allow_pickle=False)
    return buffer.getvalue()


def _pack(value: Any, where: str) -> Any:
    """A tree msgpack can hold that :func:`_unpack` turns back into ``value`` exactly:
    arrays, numpy scalars, tuples and dictionaries with non-string keys are tagged."""
    if value is None or isinstance(value, bool | str | bytes):
        return value
    if isinstance(value, RunConfig):
        return msgspec.msgpack.Ext(_CONFIG, msgspec.json.encode(value.to_builtins()))
    if isinstance(value, np.ndarray):
        if value.dtype.hasobject:
            raise TypeError(f"{where}: cannot store an array of Python objects")
        return msgspec.msgpack.Ext(_NDARRAY, _npy(value))
    if isinstance(value, np.generic):  # before float: np.float64 is a float
        if value.dtype.hasobject:
            raise TypeError(f"{where}: cannot store a numpy object scalar")
        return msgspec.msgpack.Ext(_NUMPY_SCALAR, _npy(np.asarray(value)))
    if type(value) in (int, float):
        return value
    if isinstance(value, tuple):
        items = [_pack(v, f"{where}[{i}]") for i, v in enumerate(value)]
        return msgspec.msgpack.Ext(_TUPLE, msgspec.msgpack.encode(items))
    if isinstance(value, list):
        return [_pack(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, dict):
        if all(type(k) is str for k in value):
            return {k: _pack(v, f"{where}[{k!r}]") for k, v in value.items()}
        pairs = [[_pack(k, where), _pack(v, f"{where}[{k!r}]")] for k, v in value.items()]
        return msgspec.msgpack.Ext(_KEYED, msgspec.msgpack.encode(pairs))
    raise TypeError(f"{where}: cannot store a value of type {type(value).__name__}")


def _ext_hook(code: int, data: memoryview) -> Any:
    if code in (_NDARRAY, _NUMPY_SCALAR):
        array = np.load(io.BytesIO(bytes(data)), allow_pickle=False)
        return array if code == _NDARRAY else array[()]
    if code == _TUPLE:
        return tuple(_DECODER.decode(data))
    if code == _KEYED:
        return dict(_DECODER.decode(data))  # keys were hashable: ints, floats, tuples...
    if code == _CONFIG:
        return RunConfig.from_builtins(msgspec.json.decode(data))
    raise StoreError(f"unknown value tag {code} in a stored result")


_DECODER = msgspec.msgpack.Decoder(ext_hook=_ext_hook)


def encode_result(result: SimulationResult) -> bytes:
    """``result`` as bytes: msgpack of ``{"format": 1, "fields": {name: value}}``."""
    packed = {f: _pack(getattr(result, f), f) for f in sorted(_RESULT_FIELDS)}
    return msgspec.msgpack.encode({"format": FORMAT, "fields": packed})


def decode_result(data: bytes) -> SimulationResult:
    """The :class:`SimulationResult` that :func:`encode_result` encoded."""
    decoded = _DECODER.decode(data)
    if decoded.get("format") != FORMAT:
        raise StoreError(
            f"a stored result has format {decoded.get('format')!r}; this actorrl reads "
            f"format {FORMAT}"
        )
    values = decoded["fields"]
    unknown = sorted(set(values) - _RESULT_FIELDS)
    if unknown:
        raise StoreError(
            f"a stored result has fields this actorrl does not know: {', '.join(unknown)}"
        )
    return SimulationResult(**values)


# -- the store -----------------------------------------------------------------------------


@dataclass(frozen=True)
class StoredRun:
    """One row of the store."""

    key: str
    spec: RunConfig
    label: str
    result: SimulationResult
    finished_at: str


def store_path(directory: str | Path) -> Path:
    """Where the store of an output directory lives."""
    return Path(directory) / STORE_NAME


class Store:
    """A results store (see the module documentation). Use it as a context manager, or
    call :meth:`close`: the connection is the only writer of the file."""

    def __init__(self, connection: sqlite3.Connection, path: Path) -> None:
        self._db = connection
        self.path = path

    # opening

    @classmethod
    def create(cls, directory: str | Path) -> Store:
        """Open the store of ``directory``, creating both if needed."""
        directory = Path(directory)
        if directory.exists() and not directory.is_dir():
            raise StoreError(f"output directory {directory} exists and is not a directory")
        directory.mkdir(parents=True, exist_ok=True)
        path = store_path(directory)
        return cls._connect(path, create=True)

    @classmethod
    def open(cls, directory: str | Path) -> Store:
        """Open the existing store of ``directory`` (:class:`StoreError` if there is none)."""
        directory = Path(directory)
        path = store_path(directory)
        if not directory.is_dir():
            raise StoreError(f"{directory} is not a directory with a results store")
        if not path.is_file():
            raise StoreError(
                f"{directory} has no results store ({STORE_NAME}); "
                f"run `actorrl run SCENARIO.toml --out {directory}` first"
            )
        return cls._connect(path, create=False)

    @classmethod
    def _connect(cls, path: Path, *, create: bool) -> Store:
        uri = path.resolve().as_uri() + ("?mode=rwc" if create else "?mode=rw")
        try:
            db = sqlite3.connect(uri, uri=True, timeout=30.0, isolation_level=None)
        except sqlite3.Error as exc:
            raise StoreError(f"cannot open {path}: {exc}") from None
        store = cls(db, path)
        try:
            store._prepare(create)
        except sqlite3.DatabaseError as exc:
            db.close()
            raise StoreError(f"{path} is not an actorrl results store: {exc}") from None
        except BaseException:
            db.close()
            raise
        return store

    def _prepare(self, create: bool) -> None:
        db = self._db
        db.execute("PRAGMA journal_mode=WAL")
        db.execute("PRAGMA synchronous=FULL")
        tables = {row[0] for row in db.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        if not {"meta", "runs"} <= tables:
            if tables - {"meta", "runs"} or not create:
                raise StoreError(
                    f"{self.path} is not an actorrl results store (its tables: "
                    f"{', '.join(sorted(tables)) or 'none'})"
                )
            with self._transaction():
                for statement in _SCHEMA:
                    db.execute(statement)
                db.execute(
                    "INSERT OR IGNORE INTO meta (name, value) VALUES ('format', ?)", (str(FORMAT),)
                )
        version = self._meta("format")
        if version is None:
            raise StoreError(f"{self.path} is not an actorrl results store (no format)")
        if version != str(FORMAT):
            raise StoreError(
                f"{self.path} has store format {version}; this actorrl reads format {FORMAT}"
            )

    def close(self) -> None:
        """Close the connection (the WAL is checkpointed into the file)."""
        self._db.close()

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # transactions and metadata

    @contextlib.contextmanager
    def _transaction(self) -> Iterator[None]:
        """One write transaction: committed whole, or rolled back on any exception."""
        self._db.execute("BEGIN IMMEDIATE")
        try:
            yield
        except BaseException:
            self._db.execute("ROLLBACK")
            raise
        self._db.execute("COMMIT")

    def _meta(self, name: str) -> str | None:
        row = self._db.execute("SELECT value FROM meta WHERE name = ?", (name,)).fetchone()
        return None if row is None else row[0]

    def _set_meta(self, name: str, value: str) -> None:
        self._db.execute(
            "INSERT INTO meta (name, value) VALUES (?, ?) "
            "ON CONFLICT(name) DO UPDATE SET value = excluded.value",
            (name, value),
        )

    # the scenario and its sweep

    @property
    def scenario(self) -> dict[str, Any] | None:
        """The resolved scenario bound last (its file layout, as ``scenario.json``)."""
        text = self._meta("scenario")
        return None if text is None else msgspec.json.decode(text)

    @property
    def sweep(self) -> list[str]:
        """The run keys of the bound scenario's sweep, in its expansion order."""
        text = self._meta("sweep")
        return [] if text is None else msgspec.json.decode(text, type=list[str])

    def bind(self, scenario: Scenario, specs: Sequence[RunConfig]) -> None:
        """Record ``scenario`` and its runs ``specs`` (``expand(scenario)``) as this store's.

        Raises :class:`StoreError` if the store holds another scenario's runs: one whose
        ``[environment]`` or ``[run]`` settings, seeds aside, differ.
        """
        new = msgspec.json.decode(msgspec.json.encode(scenario.to_dict()))
        old = self.scenario
        if old is not None:
            difference = _difference(_identity(old), _identity(new))
            if difference is not None:
                where, theirs, ours = difference
                raise StoreError(
                    f"{self.path} holds the runs of scenario {old.get('name')!r} with other "
                    f"settings: {where} is {theirs} there and {ours} here; use another output "
                    f"directory (--out), or delete {self.path} to start over"
                )
        keys = [run_key(spec) for spec in specs]
        with self._transaction():
            self._set_meta("scenario", msgspec.json.encode(new).decode())
            self._set_meta("sweep", msgspec.json.encode(keys).decode())

    # runs

    def keys(self) -> set[str]:
        """The keys of every finished run in the store (the bound sweep's and others)."""
        return {row[0] for row in self._db.execute("SELECT key FROM runs")}

    def pending(self, specs: Iterable[RunConfig]) -> list[RunConfig]:
        """The runs of ``specs`` that are not in the store yet, in their order."""
        done = self.keys()
        return [spec for spec in specs if run_key(spec) not in done]

    def put(self, spec: RunConfig, result: SimulationResult) -> str:
        """Store a finished run in its own transaction; return its key.

        A run already stored is replaced (identical settings give identical results).
        """
        key = run_key(spec)
        blob = encode_result(result)
        now = datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")
        with self._transaction():
            self._db.execute(
                "INSERT OR REPLACE INTO runs (key, spec, label, result, finished_at) "
                "VALUES (?, ?, ?, ?, ?)",
                (key, canonical_spec(spec), describe(spec), blob, now),
            )
        return key

    def get(self, key: str) -> StoredRun:
        """The run stored under ``key`` (``KeyError`` if there is none)."""
        row = self._db.execute(
            "SELECT key, spec, label, result, finished_at FROM runs WHERE key = ?", (key,)
        ).fetchone()
        if row is None:
            raise KeyError(key)
        return self._row(row)

    def runs(self, keys: Iterable[str] | None = None) -> list[StoredRun]:
        """The stored runs of ``keys`` (default: the bound sweep), in that order; keys
        without a row (runs not finished yet) are left out."""
        keys = self.sweep if keys is None else list(keys)
        out = []
        for key in keys:
            try:
                out.append(self.get(key))
            except KeyError:
                continue
        return out

    def all_runs(self) -> Iterator[StoredRun]:
        """Every stored run, in key order."""
        rows = self._db.execute(
            "SELECT key, spec, label, result, finished_at FROM runs ORDER BY key"
        )
        for row in rows.fetchall():
            yield self._row(row)

    def results(self) -> list[SimulationResult]:
        """The results of the bound sweep's finished runs, in expansion order."""
        return [run.result for run in self.runs()]

    def missing(self) -> list[str]:
        """The keys of the bound sweep's runs that are not in the store."""
        done = self.keys()
        return [key for key in self.sweep if key not in done]

    def raw(self) -> dict[str, tuple[str, bytes]]:
        """Every row as ``{key: (spec JSON, result bytes)}`` (to compare stores)."""
        rows = self._db.execute("SELECT key, spec, result FROM runs")
        return {key: (spec, bytes(blob)) for key, spec, blob in rows}

    def _row(self, row: tuple[Any, ...]) -> StoredRun:
        key, spec, label, blob, finished = row
        try:
            result = decode_result(bytes(blob))
            parsed = spec_from_json(spec)
        except (msgspec.DecodeError, msgspec.ValidationError, ValueError, TypeError) as exc:
            raise StoreError(f"{self.path}: run {key} ({label}) cannot be read: {exc}") from None
        if result.config is None:  # written before results carried their configuration
            result = dataclasses.replace(result, config=parsed)
        return StoredRun(key, parsed, label, result, finished)


def _identity(scenario: dict[str, Any]) -> dict[str, Any]:
    """What makes two scenarios' runs the same: the environments and the run settings,
    seeds and unset keys aside."""
    run = {k: v for k, v in scenario.get("run", {}).items() if k != "seeds" and v is not None}
    environments: dict[str, Any] = {k: scenario[k] for k in ("environment", "environments")
                                    if k in scenario}
    return {**environments, "run": run}


def _difference(old: Any, new: Any, where: str = "") -> tuple[str, str, str] | None:
    """The first key path where ``old`` and ``new`` differ, with both values as TOML."""
    if isinstance(old, dict) and isinstance(new, dict):
        for key in [*old, *(k for k in new if k not in old)]:
            path = f"{where}.{key}" if where else key
            if key not in old:
                return path, "unset", _toml(new[key])
            if key not in new:
                return path, _toml(old[key]), "unset"
            found = _difference(old[key], new[key], path)
            if found is not None:
                return found
        return None
    if old == new and type(old) is type(new):
        return None
    return where, _toml(old), _toml(new)


def _toml(value: Any) -> str:
    if value is None:
        return "unset"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {_toml(v)}" for k, v in value.items()) + "}"
    return repr(value)
