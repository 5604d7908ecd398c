"""actorrl: communication-efficient parallel reinforcement learning (dist-UCRL).

The names below load on first use, so ``import actorrl`` (and ``actorrl --help``) does
not import numpy or numba until something needs them.
"""

from __future__ import annotations

import importlib
import sys
import types
from typing import TYPE_CHECKING, Any

from actorrl._numba_cache import configure as _configure_numba_cache

_configure_numba_cache()

if TYPE_CHECKING:
    from actorrl import durations, envs, learn, solve, topology
    from actorrl.kernel_cache import warmup
    from actorrl.result import SimulationResult
    from actorrl.runtime.network import Faults
    from actorrl.simulate import ALGORITHMS, simulate

_SUBMODULES = ("durations", "envs", "learn", "solve", "topology")
_NAMES = {
    "ALGORITHMS": "actorrl.simulate",
    "Faults": "actorrl.runtime.network",
    "SimulationResult": "actorrl.result",
    "simulate": "actorrl.simulate",
    "warmup": "actorrl.kernel_cache",
}

__all__ = [
    "ALGORITHMS",
    "Faults",
    "SimulationResult",
    "durations",
    "envs",
    "learn",
    "simulate",
    "solve",
    "topology",
    "warmup",
]


def __getattr__(name: str) -> Any:
    if name in _SUBMODULES:
        value: Any = importlib.import_module(f"actorrl.{name}")
    elif name in _NAMES:
        value = getattr(importlib.import_module(_NAMES[name]), name)
    elif name == "__version__":
        from importlib import metadata

        try:
            value = metadata.version("actorrl")
        except metadata.PackageNotFoundError:  # run from a source tree that is not installed
            value = "0+unknown"
    elif not name.startswith("_"):  # any other submodule, as ``import actorrl.config`` would
        try:
            value = importlib.import_module(f"actorrl.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"actorrl.{name}":
                raise
            raise AttributeError(f"module 'actorrl' has no attribute {name!r}") from None
    else:
        raise AttributeError(f"module 'actorrl' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__, "__version__"})


class _Package(types.ModuleType):
    """``actorrl.simulate`` stays the function when the module of the same name is
    imported (``from actorrl.simulate import plan``)."""

    def __setattr__(self, name: str, value: object) -> None:
        if name == "simulate" and isinstance(value, types.ModuleType):
            return
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package
