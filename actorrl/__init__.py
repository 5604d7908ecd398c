"""actorrl: communication-efficient parallel reinforcement learning (dist-UCRL)."""

from actorrl._numba_cache import configure as _configure_numba_cache

_configure_numba_cache()

from actorrl import durations, envs, solve, topology  # noqa: E402  # noqa: E402
from actorrl.result import SimulationResult  # noqa: E402
from actorrl.runtime.network import Faults  # noqa: E402
from actorrl.simulate import ALGORITHMS, simulate  # noqa: E402

__all__ = [
    "ALGORITHMS",
    "Faults",
    "SimulationResult",
    "durations",
    "envs",
    "simulate",
    "solve",
    "topology",
]
__version__ = "0.1.0"
