"""Shared bits of the HTTP service tests."""

from __future__ import annotations

from actorrl.envs import riverswim
from actorrl.simulate import plan_run

TOKEN = "test-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}


def small_plan(agents=2, horizon=400.0, **extra):
    return plan_run(riverswim(6), agents=agents, horizon=horizon, seed=1, **extra)


def as_agent(service, agent=0):
    """The headers of the process holding agent ``agent``'s slot: the token and its key."""
    return {**AUTH, "X-Agent-Key": service.keys[agent]}
