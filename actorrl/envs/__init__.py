"""Tabular environments: the :class:`TabularMDP` type, the paper's MDPs and adapters.

* :func:`riverswim` - RiverSwim, 6 states by default (Osband et al. 2013 parameters);
* :func:`gridworld` - the four-room 7x7 grid (20 states, 4 actions);
* :func:`garnet` - seeded random communicating MDPs;
* :func:`from_arrays` - a validated MDP from your own arrays;
* :func:`from_gymnasium` - any toy-text Gymnasium environment (FrozenLake, Taxi, ...);
* :func:`check_mdp` - validate an MDP-like object, ``check_env`` style.
"""

from actorrl.envs.check import MDPWarning, check_mdp
from actorrl.envs.grid import FOUR_ROOMS, GridWorldMDP, gridworld
from actorrl.envs.mdp import TabularMDP, from_arrays
from actorrl.envs.random_mdp import garnet
from actorrl.envs.river import riverswim
from actorrl.envs.toytext import from_gymnasium

__all__ = [
    "FOUR_ROOMS",
    "GridWorldMDP",
    "MDPWarning",
    "TabularMDP",
    "check_mdp",
    "from_arrays",
    "from_gymnasium",
    "garnet",
    "gridworld",
    "riverswim",
]
