"""The served OpenAPI document is the contract: schemathesis generates requests from it
(valid and invalid, with and without the token) against a real coordinator on loopback,
with every check; then a fleet run disturbed by malformed but schema-valid messages
ends exactly as the undisturbed one."""

from __future__ import annotations

import asyncio
import threading

import pytest
import requests
import schemathesis
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.errors import Unsatisfiable
from schemathesis import GenerationMode
from schemathesis.checks import CHECKS, load_all_checks
from service_support import AUTH, TOKEN, as_agent, small_plan

from actorrl.runtime.simulation import simulate_actors
from actorrl.service.server import CoordinatorService

CASES_PER_OPERATION = 45  # 6 operations with parameters or a body x 2 modes x 2 > 1000


class ServedApp:
    """A coordinator served by a real aiohttp server in a thread of its own."""

    def __init__(self, service: CoordinatorService) -> None:
        from aiohttp import web

        self.service = service
        self.loop = asyncio.new_event_loop()
        self.runner = web.AppRunner(service.app(), access_log=None)
        self.loop.run_until_complete(self.runner.setup())
        site = web.TCPSite(self.runner, "127.0.0.1", 0)
        self.loop.run_until_complete(site.start())
        self.url = f"http://127.0.0.1:{site._server.sockets[0].getsockname()[1]}"
        self.thread = threading.Thread(target=self.loop.run_forever, daemon=True)
        self.thread.start()

    def close(self) -> None:
        async def stop() -> None:
            await self.service.close()
            await self.runner.cleanup()

        asyncio.run_coroutine_threadsafe(stop(), self.loop).result(10)
        self.loop.call_soon_threadsafe(self.loop.stop)
        self.thread.join(5)


@pytest.fixture(scope="module")
def served():
    plan = small_plan(agents=3)
    simulate_actors(small_plan(agents=3, horizon=50.0))  # compile the kernels first
    service = CoordinatorService(plan, TOKEN)
    service.max_poll = 0.05  # long polls stay short; the document says so
    service.sockets_per_agent = 64
    app = ServedApp(service)
    yield app
    app.close()


def operations(url: str):
    """The served document's operations, less the WebSocket (an HTTP client cannot speak
    it: once upgraded, the connection is the socket's; tests/service/test_server.py and
    the runs use it)."""
    document = requests.get(url + "/v1/openapi.json", timeout=5).json()
    schema = schemathesis.openapi.from_dict(document)
    schema.config.update(base_url=url)
    return [op for op in (result.ok() for result in schema.get_all_operations())
            if op.path != "/v1/ws"]


def fuzz(url, operation, mode, headers, checks, session, cases):
    """A hypothesis test of ``operation``: generated cases sent and checked."""

    @settings(max_examples=CASES_PER_OPERATION, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(case=operation.as_strategy(generation_mode=mode))
    def run(case):
        cases.append(case)
        # a copy: schemathesis adds its own headers to the dict it is given
        case.call_and_validate(base_url=url, session=session, headers=dict(headers),
                               checks=checks, timeout=30)

    return run


def test_schemathesis_finds_nothing(served):
    """Every operation, valid and invalid requests, with and without the token: all of
    schemathesis's checks pass (no 5xx, responses as documented, schema-valid requests
    accepted, schema-invalid ones refused), over at least 1,000 cases."""
    load_all_checks()
    checks = [CHECKS.get_one(name) for name in CHECKS.get_all_names()]
    session = requests.Session()
    cases = []
    for headers in (AUTH, {}):
        for mode in (GenerationMode.POSITIVE, GenerationMode.NEGATIVE):
            for operation in operations(served.url):
                try:
                    fuzz(served.url, operation, mode, headers, checks, session, cases)()
                except Unsatisfiable:  # nothing of it can be invalid: no parameters, no body
                    assert mode is GenerationMode.NEGATIVE and operation.method == "get"
                    assert operation.path in ("/v1/status", "/v1/policy", "/v1/metrics",
                                              "/v1/openapi.json")
    assert len(cases) >= 1000, len(cases)


EXPECTED: dict = {}


def undisturbed(plan):
    if "result" not in EXPECTED:
        EXPECTED["result"] = simulate_actors(plan, transport="queue")
    return EXPECTED["result"]


def malformed():
    """A schema-valid request that no agent of the run can send: speed 1 puts every step
    completion on an integer time, a horizon of 200 allows at most 200 steps."""
    agent = st.integers(0, 1)
    half = st.integers(0, 199).map(lambda n: n + 0.5)
    k = st.integers(1, 5)

    def counts(epoch, seq, a, rows, pairs, sums, steps=None):
        steps = sum(r[3] for r in rows) if steps is None else steps
        return "/v1/counts", {"agent": a, "reply_to": seq, "message": {
            "type": "Counts", "epoch": epoch, "agent": a, "steps": steps,
            "transitions": rows, "pairs": pairs, "reward_sums": sums}}

    return st.one_of(
        st.tuples(st.just("too many"), agent, st.integers(201, 10**6)).map(
            lambda t: lambda e, s: counts(e, s[t[1]], t[1], [[0, 1, 1, t[2]]], [[0, 1]],
                                          [0.0])),
        st.tuples(st.just("row twice"), agent, k).map(
            lambda t: lambda e, s: counts(e, s[t[1]], t[1], [[0, 1, 1, t[2]]] * 2,
                                          [[0, 1]], [0.0])),
        st.tuples(st.just("reward"), agent, k).map(
            lambda t: lambda e, s: counts(e, s[t[1]], t[1], [[0, 1, 1, t[2]]], [[0, 1]],
                                          [t[2] + 0.5])),
        st.tuples(st.just("no sample without a step"), agent, k).map(
            lambda t: lambda e, s: counts(e, s[t[1]], t[1], [[0, 1, 1, t[2]]], [[0, 1]],
                                          [0.0], steps=t[2] + 1)),
        st.tuples(st.just("future epoch"), agent, k).map(
            lambda t: lambda e, s: counts(e + t[2], s[t[1]], t[1], [], [], [])),
        st.tuples(st.just("progress off the grid"), agent, half).map(
            lambda t: lambda e, s: ("/v1/progress", {"agent": t[1], "reply_to": s[t[1]],
                                                     "message": {"type": "Progress",
                                                                 "epoch": e, "agent": t[1],
                                                                 "time": t[2]}})),
        st.tuples(st.just("request off the grid"), agent, half).map(
            lambda t: lambda e, s: ("/v1/sync", {"agent": t[1], "reply_to": s[t[1]],
                                                 "message": {"type": "SyncRequest",
                                                             "epoch": e, "agent": t[1],
                                                             "time": t[2]}})),
        st.tuples(st.just("report"), agent, st.integers(201, 10**6)).map(
            lambda t: lambda e, s: ("/v1/report", {"agent": t[1], "reply_to": s[t[1]],
                                                   "message": {"type": "Report",
                                                               "agent": t[1], "steps": t[2],
                                                               "triggers": 0,
                                                               "wasted_steps": 0,
                                                               "regret": [0.0] * 10,
                                                               "pseudo_regret": [0.0] * 10}})),
        st.tuples(st.just("someone else's"), agent, half).map(
            lambda t: lambda e, s: ("/v1/progress", {"agent": t[1], "reply_to": s[t[1]],
                                                     "message": {"type": "Progress",
                                                                 "epoch": e,
                                                                 "agent": 1 - t[1],
                                                                 "time": t[2]}})),
    )


@settings(max_examples=6, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(st.lists(malformed(), min_size=3, max_size=12))
async def test_a_fleet_under_malformed_messages_ends_as_the_undisturbed_run(makers):
    from aiohttp.test_utils import TestClient, TestServer

    from actorrl.service.remote import run_agent

    plan = small_plan(horizon=200.0)
    expected = await asyncio.to_thread(undisturbed, plan)
    service = CoordinatorService(plan, TOKEN)
    client = TestClient(TestServer(service.app()))
    await client.start_server()
    try:
        url = str(client.make_url("")).rstrip("/")
        agents = asyncio.gather(*(run_agent(url, TOKEN, session=client.session)
                                  for _ in range(plan.agents)))

        async def inject():
            statuses = []
            while not service.done.is_set():
                if len(service.keys) < plan.agents:  # sent by the agents' own processes
                    await asyncio.sleep(0.005)
                    continue
                for make in makers:
                    seqs = [service.transport.last_seq(i) for i in range(plan.agents)]
                    path, body = make(service.coordinator.epoch, seqs)
                    response = await client.post(path, json=body,
                                                 headers=as_agent(service, body["agent"]))
                    statuses.append((response.status, await response.text()))
                await asyncio.sleep(0)
            return statuses

        _, statuses = await asyncio.gather(agents, inject())
        assert statuses and all(status in (409, 422) for status, _ in statuses), statuses
        assert service.error is None
        result = service.result
        assert result.sync_times.tolist() == expected.sync_times.tolist()
        assert result.policies.tolist() == expected.policies.tolist()
        assert result.steps.tolist() == expected.steps.tolist()
        assert result.regret.tolist() == expected.regret.tolist()
    finally:
        await client.close()
