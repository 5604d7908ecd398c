"""An environment by name: a constructor of :mod:`actorrl.envs` and its keyword arguments.

A sweep's runs name their MDP this way (plain data: it is sent to worker processes and
kept in results stores). The kinds:

* ``riverswim``, ``gridworld``, ``garnet``: the constructors of the same name;
* ``arrays``: an ``.npz`` file (``file``) holding ``transitions`` (S, A, S) and
  ``rewards`` (S, A), optionally ``initial`` (S,), validated as
  :func:`~actorrl.envs.from_arrays` validates them;
* ``gymnasium``: a toy-text Gymnasium environment ``id`` (``"FrozenLake-v1"``), made with
  the keyword arguments of ``make`` (``{"map_name": "4x4"}``) and converted by
  :func:`~actorrl.envs.from_gymnasium` with its own options (``prune_unreachable``,
  ``reward_range``, ``deterministic_rewards``, ``name``).
"""

from __future__ import annotations

import inspect
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal

import msgspec
import numpy as np

from actorrl.envs.grid import gridworld
from actorrl.envs.mdp import TabularMDP, from_arrays
from actorrl.envs.random_mdp import garnet
from actorrl.envs.river import riverswim
from actorrl.envs.toytext import from_gymnasium
from actorrl.errors import ConfigError

ARRAYS = ("transitions", "rewards", "initial")
"""The arrays of an ``arrays`` file (``initial`` optional)."""


def arrays(file: str, deterministic_rewards: bool = False) -> TabularMDP:
    """The MDP stored in the ``.npz`` file ``file`` (see the module)."""
    path = Path(file)
    hint = "an .npz file (numpy.savez) holding transitions (S, A, S) and rewards (S, A)"
    try:
        data = np.load(path, allow_pickle=False)
    except (OSError, ValueError, zipfile.BadZipFile) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise ConfigError("environment.file",
                          f"cannot read {path}: {reason}; give {hint}") from None
    if not isinstance(data, np.lib.npyio.NpzFile):
        raise ConfigError("environment.file",
                          f"{path} holds one array, not an archive; give {hint}")
    with data:
        names = set(data.files)
        for name in ARRAYS[:2]:
            if name not in names:
                raise ConfigError("environment.file", f"{path} has no array {name!r} (it holds "
                                                      f"{', '.join(sorted(names)) or 'none'}); "
                                                      f"give {hint}")
        unknown = sorted(names - set(ARRAYS))
        if unknown:
            raise ConfigError("environment.file", f"{path} holds arrays this kind does not "
                                                  f"read: {', '.join(unknown)}; allowed: "
                                                  f"{', '.join(ARRAYS)}")
        initial = data["initial"] if "initial" in names else None
        try:
            return from_arrays(data["transitions"], data["rewards"], initial,
                               deterministic_rewards=deterministic_rewards, name=path.stem)
        except ValueError as exc:
            raise ConfigError("environment.file", f"{path}: {exc}") from None


def gymnasium(
    id: str,
    make: dict[str, Any] | None = None,
    reward_range: tuple[float, float] | list[float] | Literal["auto"] | None = None,
    prune_unreachable: bool = False,
    deterministic_rewards: bool | None = None,
    name: str | None = None,
) -> TabularMDP:
    """The Gymnasium environment ``id`` made with ``make``'s keywords, as a tabular MDP."""
    try:
        import gymnasium as gym
    except ImportError:
        raise ConfigError("environment.kind", "kind 'gymnasium' needs Gymnasium, which is not "
                                              "installed: pip install gymnasium") from None
    try:
        env = gym.make(id, **(make or {}))
    except gym.error.Error as exc:
        raise ConfigError("environment.id", f"Gymnasium has no environment {id!r}: {exc}") from None
    except TypeError as exc:
        raise ConfigError("environment.make", f"{id}: {exc}") from None
    if isinstance(reward_range, list):  # from TOML
        lo, hi = reward_range
        reward_range = (lo, hi)
    try:
        return from_gymnasium(env, reward_range=reward_range, prune_unreachable=prune_unreachable,
                              deterministic_rewards=deterministic_rewards, name=name or id)
    finally:
        env.close()


CONSTRUCTORS: dict[str, Callable[..., TabularMDP]] = {
    "riverswim": riverswim,
    "gridworld": gridworld,
    "garnet": garnet,
    "arrays": arrays,
    "gymnasium": gymnasium,
}
KINDS: tuple[str, ...] = tuple(CONSTRUCTORS)


class EnvironmentSpec(msgspec.Struct, frozen=True):
    """An environment kind (:data:`KINDS`) and its constructor's keyword arguments;
    ``name`` labels it in tables and figures (a scenario's ``[[environments]]``)."""

    kind: str
    params: dict[str, Any] = msgspec.field(default_factory=dict)
    name: str | None = None

    def build(self) -> TabularMDP:
        """Build the MDP (a fresh ``TabularMDP``)."""
        return CONSTRUCTORS[self.kind](**self.params)

    def label(self) -> str:
        """``name``, or a short description such as ``riverswim(n_states=6)``."""
        if self.name is not None:
            return self.name
        args = ", ".join(f"{k}={v!r}" for k, v in self.params.items())
        return f"{self.kind}({args})"

    def checked(self) -> TabularMDP:
        """The MDP, built once to check the kind and the arguments; raises
        :class:`~actorrl.errors.ConfigError` naming ``environment.KEY``."""
        if self.kind not in CONSTRUCTORS:
            raise ConfigError("environment.kind", f"unknown environment {self.kind!r}; "
                                                  f"allowed: {', '.join(KINDS)}")
        parameters = inspect.signature(CONSTRUCTORS[self.kind]).parameters.values()
        names = [p.name for p in parameters]
        for key in self.params:
            if key not in names:
                raise ConfigError(f"environment.{key}", f"unknown parameter of {self.kind}; "
                                                        f"allowed: {', '.join(['kind', *names])}")
        for p in parameters:
            if p.default is inspect.Parameter.empty and p.name not in self.params:
                raise ConfigError(f"environment.{p.name}",
                                  f"missing required parameter of {self.kind}")
        try:
            return self.build()
        except ConfigError:
            raise
        except (ValueError, TypeError) as exc:
            raise ConfigError("environment", f"{self.kind}: {exc}") from None
