"""Compile (or load from numba's on-disk cache) every kernel once, ahead of the real runs.

The engines' loops are numba functions compiled on first use and cached on disk (see
:mod:`actorrl._numba_cache`). :func:`warmup` runs one tiny simulation of every learner on
every engine and mode (and over HTTP when aiohttp is installed), which compiles every
kernel a run can need into the cache, then leaves a marker file there. The cache is
*warm* when that marker exists for this package's source, numba and Python versions
(:func:`is_warm`); it is *cold* when it holds no compiled kernel at all (:func:`is_cold`),
and the command line then prints a first-run notice before a run.
"""

from __future__ import annotations

import importlib.util
import platform
import time
from collections.abc import Callable
from pathlib import Path

from actorrl import _numba_cache

RUN_SECONDS = 45
"""About how long a run's kernels take to compile from a cold cache (measured on a busy
2-core machine: a small paper-riverswim6 sweep took 51 s cold and 10 s warm)."""
WARMUP_SECONDS = 75
"""About how long a cold :func:`warmup` takes (measured: 75 s cold, 4 s warm, same machine)."""


def directory() -> Path:
    """numba's cache folder for this package (see :mod:`actorrl._numba_cache`)."""
    return _numba_cache.directory()


def marker() -> Path:
    """The file whose presence says the cache holds every kernel of this installation."""
    from importlib import metadata

    versions = f"numba{metadata.version('numba')}-py{platform.python_version()}"
    return directory() / f"warm-{_numba_cache.digest()}-{versions}"


def is_warm() -> bool:
    """Whether :func:`warmup` has completed for this source, numba and Python."""
    return marker().exists()


def is_cold() -> bool:
    """Whether nothing is compiled yet: no :func:`warmup` and no cached kernel at all (the
    first run of an installation, or the first after an edit or an upgrade)."""
    return not is_warm() and not any(directory().rglob("*.nbi"))


def notice(seconds: int = RUN_SECONDS) -> str:
    """The line printed before a run (or a warm-up) that starts from a cold cache."""
    return (f"compiling kernels, first run only, ~{seconds} s "
            "(`actorrl warmup` compiles them all ahead of time)")


def cases() -> list[tuple[str, dict]]:
    """Name and ``simulate`` keywords of each warm-up run: every learner on the
    reference and actor engines and in gossip mode, every algorithm, the duration
    models, and the HTTP transport when aiohttp is installed."""
    from actorrl import durations, learn

    runs: list[tuple[str, dict]] = []
    for name in learn.names():
        runs.append((f"reference {name}", {"learner": name, "agents": 2}))
        runs.append((f"actors {name}", {"learner": name, "agents": 2, "engine": "actors"}))
        runs.append((f"gossip {name}", {"learner": name, "agents": 3, "engine": "actors",
                                        "mode": "gossip", "topology": "ring"}))
    for engine in ("reference", "actors"):
        runs.append((f"{engine} ucrl2", {"algorithm": "ucrl2", "engine": engine}))
        runs.append((f"{engine} mod-ucrl2", {"algorithm": "mod-ucrl2", "agents": 2,
                                             "engine": engine}))
        runs.append((f"{engine} periodic", {"algorithm": "periodic", "period": 20,
                                            "agents": 2, "engine": engine}))
    for model in (durations.exponential([1.0, 0.5]), durations.lognormal(0.5, [1.0, 0.5])):
        runs.append((f"actors {model.kind} speeds", {
            "agents": 2, "engine": "actors", "speeds": model, "latency": 1.0,
            "trigger": "speed-aware"}))
    runs.append(("actors constant speeds", {"agents": 2, "engine": "actors",
                                            "speeds": [1.0, 0.7], "latency": 1.0}))
    if importlib.util.find_spec("aiohttp") is not None:
        runs.append(("actors over http", {"agents": 2, "engine": "actors",
                                          "transport": "http"}))
    return runs


def warmup(progress: Callable[[str], None] | None = None, horizon: float = 300) -> float:
    """Run every warm-up case on a small RiverSwim (calling ``progress(name)`` before
    each), mark the cache warm and return the seconds it took."""
    import actorrl

    mdp = actorrl.envs.riverswim()
    start = time.perf_counter()
    for name, options in cases():
        if progress is not None:
            progress(name)
        actorrl.simulate(mdp, horizon=horizon, checkpoints=10, **options)
    seconds = time.perf_counter() - start
    path = marker()
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(f"{seconds:.1f} s\n")
    return seconds
