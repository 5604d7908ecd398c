"""What a restarted coordinator must not forget: mod-UCRL2's per-agent server triggers
made before the restart, the agents declared lost since the last snapshot, and the final
stops a sync request answering an earlier process's Finish is checked against.

In-process: a :class:`CoordinatorService` on a state file served over real HTTP on
loopback, real agent clients, the first service 'killed' at a chosen point (as under
SIGKILL: it stops at once and answers nothing more), then a new service on the same file
and port."""

from __future__ import annotations

import asyncio

import aiohttp
import msgspec
import numpy as np
import pytest
from restart_support import Dies, run_fleet, serve
from service_support import AUTH, TOKEN, as_agent

import actorrl
import actorrl.service.remote as remote
from actorrl.runtime import messages as msg
from actorrl.runtime.transport.http import HttpAgentTransport
from actorrl.service.server import CoordinatorService
from actorrl.simulate import plan_run

HORIZON = 300
AGENTS = 4


# -- 1. mod-UCRL2's server triggers ---------------------------------------------------------

MOD_KILL_EPOCH = 30  # mod-UCRL2 on RiverSwim(6), 4 agents, seed 0: 44 syncs by t = 300


@pytest.fixture(scope="module")
def mod_reference():
    return actorrl.simulate(actorrl.envs.riverswim(6), agents=AGENTS, horizon=HORIZON,
                            seed=0, engine="actors", algorithm="mod-ucrl2")


async def test_mod_ucrl2_server_triggers_survive_a_restart(tmp_path, mod_reference):
    """The coordinator counts mod-UCRL2's triggers per agent (its server decides them).
    Killed in epoch 30 and restarted, it used to count only the triggers made after the
    restart: each agent's count fell short of simulate's."""
    plan = plan_run(actorrl.envs.riverswim(6), agents=AGENTS, horizon=HORIZON, seed=0,
                    algorithm="mod-ucrl2")
    state = tmp_path / "state.sqlite"

    def kill(service, message):
        return message.get("type") == "Progress" and message.get("epoch") == MOD_KILL_EPOCH

    first = Dies(plan, TOKEN, state, kill=kill)
    second, reports = await run_fleet(first, lambda: CoordinatorService(plan, TOKEN, state))
    assert second.resume is not None and second.resume["epoch"] == MOD_KILL_EPOCH
    result = second.result
    assert result is not None
    assert result.sync_times.tolist() == mod_reference.sync_times.tolist()
    assert result.policies.tolist() == mod_reference.policies.tolist()
    assert result.triggers.tolist() == mod_reference.triggers.tolist()
    assert [r.steps for r in reports] == mod_reference.steps.tolist()


# -- 2. an agent lost since the last snapshot -----------------------------------------------

LOST_EPOCH = 40  # dist-UCRL on RiverSwim(6), 4 agents, seed 0: epoch 40 takes 4 windows
VICTIM = 0
FIRST_TIMEOUT = 4.0  # the victim is declared lost in LOST_EPOCH's first window
PATIENT = 60.0  # the restarted coordinator: nobody times out during the test


def silent_victim(gone: asyncio.Event) -> type[HttpAgentTransport]:
    """An agent transport with which agent ``VICTIM`` falls silent for good when it is
    to answer its first window of ``LOST_EPOCH`` (its machine hangs)."""

    class SilentVictim(HttpAgentTransport):
        async def to_coordinator(self, message: msg.AnyMessage, size=None) -> None:
            if (self.agent == VICTIM and type(message) is msg.Progress
                    and message.epoch == LOST_EPOCH):
                gone.set()
                await asyncio.Event().wait()
            await super().to_coordinator(message, size)

    return SilentVictim


@pytest.fixture(scope="module")
def lost_reference():
    """An uninterrupted run in which agent ``VICTIM`` is lost in ``LOST_EPOCH``."""
    plan = plan_run(actorrl.envs.riverswim(6), agents=AGENTS, horizon=HORIZON, seed=0)

    async def run():
        with pytest.MonkeyPatch.context() as patch:
            patch.setattr(remote, "HttpAgentTransport", silent_victim(asyncio.Event()))
            service = CoordinatorService(plan, TOKEN, agent_timeout=FIRST_TIMEOUT)
            return await run_fleet(service, None, victim=VICTIM)

    service, reports = asyncio.run(run())
    assert service.coordinator.log.lost == [{"agent": VICTIM, "epoch": LOST_EPOCH}]
    return service.result, reports


def lost_after_the_loss(service, message) -> bool:
    """Die on the first progress that arrives after the victim was declared lost."""
    return bool(message.get("type") == "Progress" and service.coordinator.log.lost)


@pytest.mark.parametrize("moment", ["window", "cut"])
async def test_an_agent_lost_since_the_last_snapshot_stays_lost(tmp_path, monkeypatch,
                                                                 lost_reference, moment):
    """Agent 0 is declared lost (agent timeout) in epoch 40's first window; the coordinator
    is killed in a later window of that epoch, or right after saving its cut, before the
    epoch's sync. The restarted coordinator used to take agent 0 back into the fleet (its
    loss was only in the next snapshot): it let it rejoin and waited for it until the
    timeout declared it lost again, and with the cut stored it failed (the cut has no
    stop for agent 0). Now the loss is stored when declared: the restarted coordinator
    refuses agent 0 at once, and the run equals the uninterrupted run with that loss."""
    reference, reference_reports = lost_reference
    plan = plan_run(actorrl.envs.riverswim(6), agents=AGENTS, horizon=HORIZON, seed=0)
    gone = asyncio.Event()
    monkeypatch.setattr(remote, "HttpAgentTransport", silent_victim(gone))
    state = tmp_path / "state.sqlite"
    if moment == "window":
        first = Dies(plan, TOKEN, state, agent_timeout=FIRST_TIMEOUT, kill=lost_after_the_loss)
    else:
        first = Dies(plan, TOKEN, state, agent_timeout=FIRST_TIMEOUT, cut_epoch=LOST_EPOCH)
    refused: list = []

    async def rejoin(second, session, url) -> None:
        # the victim's process comes back with its key: the fleet went on without it
        async with session.post(f"{url}/v1/join", json={"agent": VICTIM},
                                headers=as_agent(second, VICTIM)) as response:
            refused.append((response.status, await response.text()))

    second, reports = await run_fleet(
        first, lambda: CoordinatorService(plan, TOKEN, state, agent_timeout=PATIENT),
        victim=VICTIM, started=rejoin)
    assert first.coordinator.log.lost == [{"agent": VICTIM, "epoch": LOST_EPOCH}]
    assert first.coordinator.epoch == LOST_EPOCH  # killed before the epoch's sync
    assert second.resume is not None and second.resume["epoch"] == LOST_EPOCH
    assert (second.resume["cut"] is not None) == (moment == "cut")
    assert refused and refused[0][0] == 409 and "declared lost" in refused[0][1], refused
    assert second.coordinator.log.lost == [{"agent": VICTIM, "epoch": LOST_EPOCH}]
    result = second.result
    assert result is not None
    assert result.sync_times.tolist() == reference.sync_times.tolist()
    assert result.policies.tolist() == reference.policies.tolist()
    np.testing.assert_array_equal(result.steps, reference.steps)
    np.testing.assert_array_equal(result.triggers, reference.triggers)
    assert result.details == reference.details
    assert [r.steps for r in reports[1:]] == [r.steps for r in reference_reports[1:]]


# -- 3. a sync request answering an earlier process's Finish -------------------------------

async def test_a_sync_request_answering_an_earlier_finish_is_checked_exactly(tmp_path):
    """After the run had ended, a sync request answering a Finish of the process before
    the restart is checked against that agent's stored final stop, as one answering this
    process's Finish: a trigger after the stop is refused (it used to be checked against
    the horizon only)."""
    from service_support import small_plan

    from actorrl.service.store import StateStore

    plan = small_plan(agents=2, horizon=400.0)
    state = tmp_path / "state.sqlite"
    store = StateStore(state)
    store.put("plan", msgspec.json.encode(plan).decode())
    store.put("restarts", "0")
    times = [0.0, 1.0, 2.0, 3.0]
    store.save_snapshot(3, 0, np.zeros((6, 2, 6), dtype=np.int64), np.zeros((6, 2)),
                        {"times": times, "samples": [0] * 4, "policies": [[0] * 6] * 4,
                         "evi_iterations": [1] * 4, "lost": [], "everyone": [0, 1]})
    store.save_end(3, {0: 10.0, 1: 400.0}, [])
    store.save_member(0, "key-0")
    store.save_member(1, "key-1")
    store.close()
    service = CoordinatorService(plan, TOKEN, state)
    runner, port = await serve(service)
    url = f"http://127.0.0.1:{port}"

    def request(agent, time):
        return {"agent": agent, "reply_to": 1,  # the first process's Finish
                "message": {"type": "SyncRequest", "epoch": 3, "agent": agent, "time": time}}

    try:
        async with aiohttp.ClientSession() as session:
            headers = {**AUTH, "X-Agent-Key": "key-0"}
            async with session.post(f"{url}/v1/sync", json=request(0, 20.0),
                                    headers=headers) as response:
                late = response.status, await response.text()
            async with session.post(f"{url}/v1/sync", json=request(0, 10.0),
                                    headers=headers) as response:
                kept = response.status, await response.text()
    finally:
        await runner.cleanup()
    assert late[0] == 409 and "window" in late[1], late
    assert kept[0] == 200, kept


async def test_a_snapshot_without_server_triggers_or_stored_losses_resumes(tmp_path):
    """A state file of an earlier version (a snapshot log without ``server_triggers``, no
    ``lost`` key) resumes: no trigger and no loss before its snapshot but the log's."""
    from service_support import small_plan

    from actorrl.service.store import StateStore

    plan = small_plan(agents=2, algorithm="mod-ucrl2")
    state = tmp_path / "state.sqlite"
    store = StateStore(state)
    store.save_snapshot(3, 0, np.zeros((6, 2, 6), dtype=np.int64), np.zeros((6, 2)),
                        {"times": [0.0, 1.0, 2.0, 3.0], "samples": [0] * 4,
                         "policies": [[0] * 6] * 4, "evi_iterations": [1] * 4,
                         "lost": [{"agent": 1, "epoch": 2}], "everyone": [0]})
    store.close()
    service = CoordinatorService(plan, TOKEN, state)
    try:
        assert service.resume is not None and service.resume["lost"] == []
        assert await service.coordinator._resume(service.resume) == (3.0, 1.0)
        assert service.coordinator.server_triggers == [0, 0]
        assert service.coordinator.everyone == [0]
        assert service.coordinator.log.lost == [{"agent": 1, "epoch": 2}]
        assert service.lost_before == {1}
    finally:
        await service.close()

