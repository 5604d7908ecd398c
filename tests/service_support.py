"""Shared bits of the HTTP service tests."""

from __future__ import annotations

from actorrl.envs import riverswim
from actorrl.simulate import plan_run

TOKEN = "test-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}


def small_plan(agents=2, horizon=400.0, **extra):
    return plan_run(riverswim(6), agents=agents, horizon=horizon, seed=1, **extra)
