"""The gossip peers' exact protocol, run in memory: it ends as ``simulate(mode="gossip")``
for every clock model, and its pause rule decides only on complete reports."""

from __future__ import annotations

import math

import numpy as np
import pytest
from peer_support import MemoryFleet, exchange, ledgers
from service_support import small_plan

import actorrl
from actorrl.envs import riverswim
from actorrl.runtime.gossip import _digest
from actorrl.service.peer_protocol import Reached, Round

LINE = {0: [1], 1: [0, 2], 2: [1, 3], 3: [2]}


@pytest.mark.parametrize(("agents", "horizon", "speeds"), [
    (4, 600.0, None),
    (4, 600.0, [1.0, 2.5, 0.7, 1.3]),
    (4, 500.0, actorrl.durations.exponential([1.0, 2.0, 1.0, 0.5])),
    (4, 500.0, actorrl.durations.lognormal(0.5)),
    (1, 400.0, None),
])
def test_the_protocol_ends_as_simulate_gossip(agents, horizon, speeds):
    plan = small_plan(agents=agents, horizon=horizon, speeds=speeds,
                      algorithm="ucrl2" if agents == 1 else "dist-ucrl")
    graph = {i: [j for j in LINE.get(i, []) if j < agents] for i in range(agents)}
    fleet = ledgers(plan, graph)
    exchange(fleet)
    assert all(ledger.over for ledger in fleet)
    reports = [ledger.peer.finish() for ledger in fleet]
    res = actorrl.simulate(riverswim(6), agents=agents, horizon=horizon, seed=1,
                           engine="actors", mode="gossip", speeds=speeds,
                           algorithm="ucrl2" if agents == 1 else "dist-ucrl")
    assert [_digest(ledger.peer) for ledger in fleet] == res.details["peer_digests"]
    np.testing.assert_array_equal([0.0, *plan.grid.times(fleet[0].sync_times)], res.sync_times)
    assert [r.steps for r in reports] == res.steps.tolist()
    assert [r.triggers for r in reports] == res.triggers.tolist()
    np.testing.assert_allclose([r.regret for r in reports], res.regret, rtol=0, atol=1e-9)
    assert res.sync_rounds > 10


def test_the_pause_waits_for_every_peer():
    r = Round(0, 0.0, 3, 100.0)
    assert r.decision() is None
    r.record(Reached(0, 1, 40.0, 40.0))
    r.record(Reached(0, 0, 50.0))
    assert r.decision() is None  # peer 2 may still trigger before 40
    r.record(Reached(0, 2, 39.0))
    assert r.decision() is None
    r.record(Reached(0, 2, 40.0))
    assert r.decision() == 40.0  # a bound at the trigger itself: a tie is not earlier


def test_the_run_ends_when_every_peer_reports_the_horizon():
    r = Round(3, 10.0, 2, 100.0)
    r.record(Reached(3, 0, 100.0))
    assert r.decision() is None
    r.record(Reached(3, 1, 100.0))
    assert r.decision() == 100.0


def test_an_earlier_trigger_moves_the_pause():
    r = Round(0, 0.0, 3, 100.0)
    for report in (Reached(0, 0, 60.0, 60.0), Reached(0, 1, 60.0), Reached(0, 2, 20.0, 20.0)):
        r.record(report)
    assert r.decision() == 20.0
    assert math.isinf(Round(0, 0.0, 1, 1.0).bound[0])


def _ends_as_simulate(ledgers, plan, topology="complete"):
    reports = [ledger.peer.finish() for ledger in ledgers]
    res = actorrl.simulate(riverswim(6), agents=plan.agents, horizon=plan.horizon, seed=1,
                           engine="actors", mode="gossip", speeds=plan.speeds)
    assert [_digest(ledger.peer) for ledger in ledgers] == res.details["peer_digests"]
    assert [r.steps for r in reports] == res.steps.tolist()
    assert [r.triggers for r in reports] == res.triggers.tolist()
    np.testing.assert_allclose([r.regret for r in reports], res.regret, rtol=0, atol=1e-9)
    np.testing.assert_allclose([r.pseudo_regret for r in reports], res.pseudo_regret,
                               rtol=0, atol=1e-9)


@pytest.mark.parametrize("lost", [0, 2])
@pytest.mark.parametrize("moment", ["reports", "paused", "synced"])
def test_a_lost_peer_replaced_from_its_neighbours_ends_as_simulate(lost, moment):
    """Peer ``lost`` is lost in epoch 7 (while reports fly, paused before the counts
    are all in, or just synced) with what was in flight to it; its replacement re-draws
    its steps from the neighbours' history and the run ends as the uninterrupted one."""
    plan = small_plan(agents=4, horizon=500.0, speeds=[1.0, 2.5, 0.7, 1.3])
    fleet = MemoryFleet(plan, LINE)
    at = {"reports": lambda ls: ls[lost].epoch == 7,
          "paused": lambda ls: ls[lost].epoch == 7 and ls[lost].tau is not None,
          "synced": lambda ls: ls[lost].epoch == 7 and ls[lost].peer.synced}[moment]
    fleet.run(at)
    fleet.replace(lost)
    fleet.run()
    assert all(ledger.over for ledger in fleet.ledgers)
    _ends_as_simulate(fleet.ledgers, plan)
