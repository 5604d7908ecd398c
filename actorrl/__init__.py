"""actorrl: communication-efficient parallel reinforcement learning (dist-UCRL)."""

from actorrl import envs, solve
from actorrl.result import SimulationResult
from actorrl.simulate import ALGORITHMS, simulate

__all__ = ["ALGORITHMS", "SimulationResult", "envs", "simulate", "solve"]
__version__ = "0.1.0"
