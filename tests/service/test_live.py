"""The live fleet page: the monitor's figures (against a served run's result), its routes
behind the token, ``serve`` printing its address, and the page in a real headless Chromium."""

from __future__ import annotations

import asyncio
import json
import os
import re
import subprocess
import threading
import time
from pathlib import Path

import aiohttp
import numpy as np
import pytest
from aiohttp import web
from aiohttp.test_utils import TestClient, TestServer
from process_support import CLI, SCENARIO, serving_port
from service_support import AUTH, TOKEN, small_plan

from actorrl.runtime import messages as msg
from actorrl.service import live
from actorrl.service.remote import run_agent
from actorrl.service.server import CoordinatorService

CHROMIUM = Path("/usr/bin/chromium")
CHROMEDRIVER = Path("/usr/bin/chromedriver")
STATIC = Path(live.__file__).parent / "static"


def counts(agent, steps, rewards, epoch=0):
    """A Counts upload of ``steps`` samples of pair (0, 1) whose rewards sum to ``rewards``."""
    return msg.Counts(epoch, agent, steps, [(0, 1, 1, steps)], [(0, 1)], [rewards])


def monitor_of(plan):
    from actorrl.runtime.transport.http import HttpServerTransport

    coordinator = plan.coordinator(HttpServerTransport(plan.agents))
    return live.FleetMonitor(plan, coordinator), coordinator


# -- the monitor ------------------------------------------------------------------------------
def test_regret_is_gain_times_steps_minus_rewards_at_each_sync():
    plan = small_plan(agents=2)
    monitor, coordinator = monitor_of(plan)
    monitor.synced([])  # the initial sync: nothing uploaded
    monitor.received(0, counts(0, 4, 1.5))
    monitor.received(1, counts(1, 3, 0.0))
    coordinator.counts.total = 7
    monitor.synced([0.02])
    monitor.received(0, counts(0, 2, 2.0, epoch=1))
    coordinator.counts.total = 9
    monitor.synced([0.02, 0.04])
    g = plan.gain
    expected = [[0.0, 0.0], [4 * g - 1.5, 3 * g], [6 * g - 3.5, 3 * g]]
    np.testing.assert_allclose(monitor.regret_at_syncs(), expected)
    snap = monitor.snapshot("running")
    assert snap["regret_known"] is True
    assert [a["regret"] for a in snap["agents"]] == pytest.approx(expected[-1])
    assert [a["steps"] for a in snap["agents"]] == [6, 3]
    assert snap["mean_regret"] == pytest.approx(np.mean(expected[-1]))
    assert snap["round_seconds"] == {"count": 2, "last": 0.04, "p50": pytest.approx(0.03),
                                     "p95": pytest.approx(0.039)}
    assert snap["series"]["latency"] == [[1, 0.02], [2, 0.04]]


def test_uploads_not_yet_pooled_keep_the_regret_known():
    """Between two syncs the service accepts uploads before the coordinator pools them:
    the regret of the committed steps is still known (it was withheld here once)."""
    plan = small_plan(agents=2)
    monitor, _ = monitor_of(plan)
    monitor.synced([])
    monitor.received(0, counts(0, 4, 1.5))  # accepted, not yet pooled: total is still 0
    snap = monitor.snapshot("running")
    assert snap["regret_known"] is True
    assert snap["agents"][0]["regret"] == pytest.approx(4 * plan.gain - 1.5)


def test_the_final_figures_are_the_reports():
    plan = small_plan(agents=2)
    monitor, coordinator = monitor_of(plan)
    monitor.joined(0)
    monitor.joined(1)
    coordinator.log.times = [0.0]
    monitor.synced([])
    monitor.received(0, counts(0, 4, 1.5))
    coordinator.counts.total = 4
    coordinator.log.times = [0.0, 4.0]
    monitor.synced([0.01])
    n = len(plan.checkpoints)
    monitor.received(0, msg.Report(0, 400, 3, 0, [1.0] * (n - 1) + [12.5], [0.0] * n))
    snap = monitor.snapshot("running")
    assert snap["agents"][0]["status"] == "finished" and snap["agents"][0]["steps"] == 400
    assert snap["agents"][0]["regret"] == 12.5 and snap["agents"][0]["time"] == plan.horizon
    assert snap["series"]["regret"][-1][0] == 4.0  # not every agent reported: no final point
    monitor.received(1, msg.Report(1, 400, 2, 0, [1.0] * (n - 1) + [7.5], [0.0] * n))
    final = monitor.snapshot("finished")["series"]["regret"][-1]
    assert final == [plan.horizon, 10.0]


def test_statuses_follow_joins_losses_and_replacements():
    plan = small_plan(agents=3)
    monitor, coordinator = monitor_of(plan)
    assert [monitor.status(i) for i in range(3)] == ["waiting"] * 3
    for agent in (0, 1, 2):
        monitor.joined(agent)
    monitor.joined(1)  # a reconnection of the same slot
    coordinator.log.lost.append({"agent": 2, "epoch": 5})
    assert [monitor.status(i) for i in range(3)] == ["running", "rejoined", "lost"]
    snap = monitor.snapshot("running")
    assert snap["fleet"] == {"joined": 3, "lost": 1, "replaced": 0, "finished": 0}
    monitor.joined(2, takeover=True)  # a lost slot stays lost (the server refuses joins)
    assert monitor.status(2) == "lost" and monitor.replacements == [0, 0, 1]
    monitor.joined(0, takeover=True)  # agent 0's process died: a new one took its slot
    assert monitor.status(0) == "replaced" and monitor.replacements == [1, 0, 1]
    monitor.joined(0)  # that process reconnecting is no second replacement
    assert monitor.replacements == [1, 0, 1]
    assert monitor.snapshot("running")["fleet"]["replaced"] == 2
    assert [a["joins"] for a in monitor.snapshot("running")["agents"]] == [3, 2, 2]


def test_contact_and_simulated_time_are_tracked():
    plan = small_plan(agents=2)
    monitor, _ = monitor_of(plan)
    before = time.time()
    monitor.joined(0)
    monitor.received(0, msg.Progress(0, 0, 12.0))
    monitor.received(0, msg.SyncRequest(0, 0, 9.0))  # an earlier time does not go back
    snap = monitor.snapshot("waiting")
    assert snap["agents"][0]["time"] == 12.0 and snap["agents"][1]["time"] == 0.0
    assert before <= snap["agents"][0]["last_contact"] <= time.time()
    assert snap["agents"][1]["last_contact"] is None


def test_regret_is_withheld_when_the_uploads_are_not_all_known():
    plan = small_plan(agents=2)
    monitor, coordinator = monitor_of(plan)
    monitor.received(0, counts(0, 4, 1.5))
    coordinator.counts.total = 10  # the coordinator pooled uploads this monitor never saw
    monitor.synced([])
    snap = monitor.snapshot("running")
    assert snap["regret_known"] is False and snap["mean_regret"] is None
    assert snap["agents"][0]["regret"] is None and snap["series"]["regret"] == []
    resumed = live.FleetMonitor(plan, coordinator, resumed=True)
    assert resumed.regret_known is False


def test_chart_series_are_thinned_to_a_bounded_size():
    points = [(float(t), t) for t in range(2000)]
    thinned = live._thin(points)
    assert len(thinned) == live.MAX_POINTS
    assert thinned[0] == [0.0, 0] and thinned[-1] == [1999.0, 1999]
    assert [p[1] for p in thinned] == sorted({p[1] for p in thinned})
    assert live._thin(points[:5]) == [list(p) for p in points[:5]]


async def test_the_monitor_matches_a_served_runs_result():
    """A real run over HTTP (aiohttp on loopback, three real agent clients): the regret
    the monitor computes from the uploads at every sync is the result's regret curve at
    that time, its steps add up to the pooled samples, and its final figures are the
    result's."""
    plan = small_plan(agents=3, horizon=1500.0, checkpoints=1500)  # a checkpoint per step
    service = CoordinatorService(plan, TOKEN)
    client = TestClient(TestServer(service.app()))
    await client.start_server()
    try:
        url = str(client.make_url("")).rstrip("/")
        await asyncio.gather(*(run_agent(url, TOKEN, session=client.session)
                               for _ in range(plan.agents)))
        await service.done.wait()
    finally:
        await client.close()
    result, monitor = service.result, service.live
    assert result is not None and result.sync_rounds > 10
    by_sync = monitor.regret_at_syncs()
    assert by_sync.shape == (result.sync_rounds, plan.agents)
    np.testing.assert_array_equal(np.array(monitor.sync_steps).sum(axis=1), result.sync_samples)
    checkpoint = {float(c): k for k, c in enumerate(result.checkpoints)}
    compared = 0
    for k, t in enumerate(result.sync_times):
        if t in checkpoint:  # unit speeds: every agent's steps by t are its t steps
            np.testing.assert_array_equal(np.array(monitor.sync_steps)[k], t)
            np.testing.assert_allclose(by_sync[k], result.regret[:, checkpoint[t]],
                                       rtol=1e-12, atol=1e-9)
            compared += 1
    assert compared == result.sync_rounds - 1  # all but the initial sync at t = 0
    snap = monitor.snapshot("finished")
    assert [a["regret"] for a in snap["agents"]] == pytest.approx(result.regret[:, -1].tolist())
    assert [a["steps"] for a in snap["agents"]] == result.steps.tolist()
    assert snap["mean_regret"] == pytest.approx(result.average_regret[-1])
    assert snap["rounds"] == result.sync_rounds and snap["regret_known"]
    assert snap["round_seconds"]["count"] == result.sync_rounds - 1
    assert {a["status"] for a in snap["agents"]} == {"finished"}


async def test_a_lost_agent_shows_as_lost_on_a_served_run():
    """Agent 1 joins and then stays silent: the coordinator declares it lost after the
    agent timeout and finishes with agent 0; a process joining slot 1 afterwards is
    refused (409), so the slot stays lost."""
    plan = small_plan(agents=2)
    service = CoordinatorService(plan, TOKEN, agent_timeout=8.0)
    client = TestClient(TestServer(service.app()))
    await client.start_server()
    try:
        url = str(client.make_url("")).rstrip("/")
        agent = asyncio.ensure_future(run_agent(url, TOKEN, agent=0, session=client.session))
        await client.post("/v1/join", json={"agent": 1}, headers=AUTH)
        await agent
        await service.done.wait()
        assert (await client.post("/v1/join", json={"agent": 1}, headers=AUTH)).status == 409
    finally:
        await client.close()
    snap = service.live.snapshot("finished")
    assert [a["status"] for a in snap["agents"]] == ["finished", "lost"]
    assert snap["fleet"] == {"joined": 2, "lost": 1, "replaced": 0, "finished": 1}
    assert snap["agents"][1]["joins"] == 1 and snap["agents"][1]["steps"] == 0
    assert snap["mean_regret"] == pytest.approx(service.result.regret[0, -1])  # agent 0's
    assert snap["series"]["regret"][-1] == [plan.horizon, snap["mean_regret"]]


# -- the routes -------------------------------------------------------------------------------
async def test_the_page_and_its_assets_are_public_and_the_stream_needs_the_token(
        service_client):
    _, client = service_client
    for path, kind in [("/live", "text/html"), ("/live/live.js", "text/javascript"),
                       ("/live/live.css", "text/css")]:
        response = await client.get(path)
        assert response.status == 200 and response.content_type == kind, path
    response = await client.get("/live/events")
    assert response.status == 401 and "missing bearer token" in (await response.json())["error"]
    response = await client.get("/live/events", headers={"Authorization": "Bearer nope"})
    assert response.status == 403
    response = await client.get("/live/nothing.js", headers=AUTH)
    assert response.status == 404 and "no asset" in (await response.json())["error"]
    assert (await client.get("/live/nothing.js")).status == 401  # only the page is public


def test_the_page_loads_nothing_from_outside():
    """No CDN, no remote font or script: every reference is relative to the page."""
    html = (STATIC / "live.html").read_text()
    refs = re.findall(r'(?:src|href)="([^"]+)"', html)
    assert sorted(refs) == ["data:,", "live/live.css", "live/live.js"]  # data: no favicon
    for name in ("live.html", "live.js", "live.css"):
        text = (STATIC / name).read_text().replace("http://www.w3.org/2000/svg", "")
        assert not re.search(r"https?://|@import|url\(", text), name


def test_every_static_file_is_package_data():
    """pyproject.toml ships each file of actorrl/service/static/ with the package."""
    import tomllib

    root = Path(__file__).resolve().parents[2]
    config = tomllib.loads((root / "pyproject.toml").read_text())
    patterns = config["tool"]["setuptools"]["package-data"]["actorrl.service"]
    shipped = {f for pattern in patterns for f in (root / "actorrl/service").glob(pattern)}
    assert set(STATIC.iterdir()) == shipped
    assert {f.name for f in shipped} == {"live.html", *live.ASSETS}


async def test_the_stream_sends_snapshots_and_ends_with_the_run(service_client):
    service, client = service_client
    response = await client.get("/live/events", headers=AUTH)
    assert response.status == 200 and response.content_type == "text/event-stream"
    first = await read_event(response)
    assert first["state"] == "waiting" and first["fleet"]["joined"] == 0
    url = str(client.make_url("")).rstrip("/")
    run = asyncio.gather(*(run_agent(url, TOKEN, session=client.session) for _ in range(2)))
    snapshots = [first]
    while snapshots[-1]["state"] != "finished":
        snapshots.append(await asyncio.wait_for(read_event(response), 30))
    await run
    assert await response.content.read() == b""  # the stream ended with the run
    assert [s["fleet"]["joined"] for s in snapshots] == sorted(s["fleet"]["joined"]
                                                               for s in snapshots)
    rounds = [s["rounds"] for s in snapshots]
    assert rounds == sorted(rounds) and rounds[-1] == service.result.sync_rounds
    assert snapshots[-1]["mean_regret"] == pytest.approx(service.result.average_regret[-1])


async def test_the_stream_sends_keepalives_and_stops_on_shutdown(monkeypatch):
    monkeypatch.setattr(live, "KEEPALIVE", 0.05)
    service = CoordinatorService(small_plan(), TOKEN)
    client = TestClient(TestServer(service.app()))
    await client.start_server()
    response = await client.get("/live/events", headers=AUTH)
    await read_event(response)
    line = await asyncio.wait_for(response.content.readline(), 5)
    assert line == b": keepalive\n"
    await asyncio.wait_for(client.close(), 10)  # a waiting stream does not hold it up


async def read_event(response) -> dict:
    """The next ``fleet`` event of a live stream (keep-alive comments skipped)."""
    data = None
    while True:
        line = (await response.content.readline()).decode()
        assert line, "the stream ended"
        if line.startswith("data: "):
            data = json.loads(line[6:])
        elif line == "\n" and data is not None:
            return data


# -- serve ------------------------------------------------------------------------------------


@pytest.mark.parametrize("given", [True, False])
def test_serve_prints_the_page_address(tmp_path, given):
    path = tmp_path / "fleet.toml"
    path.write_text(SCENARIO.format(agents=2, horizon=400))
    env = {k: v for k, v in os.environ.items() if k != "ACTORRL_TOKEN"}
    if given:
        env["ACTORRL_TOKEN"] = TOKEN
    server = subprocess.Popen([*CLI, "serve", "-s", str(path), "--port", "0"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        port = serving_port(server)
        page = f"http://127.0.0.1:{port}/live"
        if given:
            assert server.stderr.readline() == f"live page: {page} (it asks for the token)\n"
            token = TOKEN
        else:
            token = re.fullmatch(r"token: (\S+)\n", server.stdout.readline()).group(1)
            assert server.stdout.readline() == f"live page: {page}#token={token}\n"

        async def fetch():
            async with aiohttp.ClientSession() as session:
                async with session.get(page) as response:
                    assert response.status == 200 and "live/live.js" in await response.text()
                headers = {"Authorization": f"Bearer {token}"}
                async with session.get(page + "/events", headers=headers) as response:
                    return await read_event(response)

        assert asyncio.run(fetch())["state"] == "waiting"
    finally:
        server.terminate()
        server.communicate(timeout=30)
    if given:
        assert server.returncode == 0


# -- the page in a real browser ---------------------------------------------------------------
class ServedRun:
    """A coordinator service and in-process HTTP agents on loopback, in an event loop of
    their own (a background thread), for a browser driven from the test's thread."""

    def __init__(self, plan, token: str) -> None:
        self.plan, self.token = plan, token
        self.loop = asyncio.new_event_loop()
        self.thread = threading.Thread(target=self.loop.run_forever, daemon=True)
        self.thread.start()
        self.port = self.call(self._start())
        self.agents = None

    def call(self, coroutine, timeout: float = 60):
        return asyncio.run_coroutine_threadsafe(coroutine, self.loop).result(timeout)

    async def _start(self) -> int:
        self.service = CoordinatorService(self.plan, self.token)
        self.runner = web.AppRunner(self.service.app(), access_log=None)
        await self.runner.setup()
        site = web.TCPSite(self.runner, "127.0.0.1", 0)
        await site.start()
        return site._server.sockets[0].getsockname()[1]

    def start_agents(self, seconds_per_unit: float, stagger: float) -> None:
        """Start the agents one by one, ``stagger`` seconds apart."""

        async def agents():
            url = f"http://127.0.0.1:{self.port}"
            async with aiohttp.ClientSession(connector=aiohttp.TCPConnector(limit=0)) as s:
                tasks = []
                for _ in range(self.plan.agents):
                    tasks.append(asyncio.create_task(run_agent(
                        url, self.token, seconds_per_unit=seconds_per_unit, session=s)))
                    await asyncio.sleep(stagger)
                await asyncio.gather(*tasks)
                await self.service.done.wait()

        self.agents = asyncio.run_coroutine_threadsafe(agents(), self.loop)

    def close(self) -> None:
        if self.agents is not None and not self.agents.done():
            self.agents.cancel()
        self.call(self.service.close())
        self.call(self.runner.cleanup())
        self.loop.call_soon_threadsafe(self.loop.stop)
        self.thread.join(10)


@pytest.fixture
def browser():
    if not CHROMIUM.exists():
        if os.environ.get("ACTORRL_REQUIRE_BROWSER"):
            pytest.fail(f"ACTORRL_REQUIRE_BROWSER is set but {CHROMIUM} is missing: "
                        "apt-get install -y chromium chromium-driver")
        pytest.skip(f"no {CHROMIUM} (apt-get install -y chromium chromium-driver)")
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = str(CHROMIUM)
    for flag in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                 "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run", "--window-size=1280,900",
                 "--hide-scrollbars"):
        options.add_argument(flag)
    driver = webdriver.Chrome(service=Service(str(CHROMEDRIVER)), options=options)
    yield driver
    driver.quit()


def wait_for(condition, timeout: float = 60, what: str = "the page"):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError(f"{what}: not within {timeout} s")


def test_the_page_in_a_real_browser_shows_the_fleet_live(browser):
    """Headless Chromium on a served run of 8 in-process HTTP agents joining one by one:
    the page asks for the token (and refuses a wrong one), then shows the agents joining,
    the epoch and rounds growing while the run goes on, and the run's final figures.
    With $ACTORRL_LIVE_SCREENSHOT set, it saves a screenshot of the page mid-run there."""
    from selenium.webdriver.common.by import By

    plan = small_plan(agents=8, horizon=12_000.0)
    shot = os.environ.get("ACTORRL_LIVE_SCREENSHOT")
    run = ServedRun(plan, TOKEN)
    text = lambda element_id: browser.find_element(By.ID, element_id).text  # noqa: E731
    try:
        page = f"http://127.0.0.1:{run.port}/live"
        browser.get(page)
        wait_for(lambda: browser.find_element(By.ID, "login").is_displayed(), 30, "the form")
        browser.find_element(By.ID, "token").send_keys("wrong")
        browser.find_element(By.CSS_SELECTOR, "#login button").click()
        wait_for(lambda: "wrong bearer token" in text("login-error"), 30, "the refusal")

        browser.get(page + "#token=" + TOKEN)
        wait_for(lambda: text("state") == "waiting", 30, "the waiting fleet")
        assert "#token" not in browser.current_url  # taken out of the address bar
        assert text("agents-count") == "0 / 8"
        rows = browser.find_elements(By.CSS_SELECTOR, "#agents tbody tr")
        assert [r.get_attribute("data-status") for r in rows] == ["waiting"] * 8

        run.start_agents(seconds_per_unit=0.002 if shot else 0.0006, stagger=0.4)
        joined = {wait_for(lambda: text("agents-count"), 5)}
        while "8 / 8" not in joined:
            joined.add(text("agents-count"))
            time.sleep(0.05)
        assert len(joined) >= 3, joined  # seen joining, not only before and after
        wait_for(lambda: text("state") == "running", 30, "the running fleet")
        epochs, rounds = [], []
        deadline = time.monotonic() + 60
        while len(set(rounds)) < 4 and time.monotonic() < deadline:
            epochs.append(int(text("epoch").replace(",", "")))
            rounds.append(int(text("rounds").replace(",", "")))
            time.sleep(0.4)
        assert len(set(rounds)) >= 4 and rounds == sorted(rounds), rounds
        assert epochs == sorted(epochs) and epochs[-1] > epochs[0]
        statuses = {r.get_attribute("data-status")
                    for r in browser.find_elements(By.CSS_SELECTOR, "#agents tbody tr")}
        assert statuses == {"running"}
        regret = float(text("regret").replace(",", ""))  # known while the run goes on
        assert regret > 0 and not text("regret-detail").startswith("unknown")
        assert browser.find_elements(By.CSS_SELECTOR, "#chart-rounds polyline")
        if shot:  # when the fleet is halfway through the run
            wait_for(lambda: float(text("time").replace(",", "")) >= plan.horizon / 2, 60,
                     "half the horizon")
            height = browser.execute_script("return document.documentElement.scrollHeight")
            browser.execute_cdp_cmd("Emulation.setDeviceMetricsOverride", {
                "width": 1280, "height": height, "deviceScaleFactor": 1, "mobile": False})
            browser.save_screenshot(shot)

        wait_for(lambda: text("state") == "finished", 120, "the end of the run")
        result = run.service.result
        wait_for(lambda: text("rounds") == f"{result.sync_rounds:,}", 10, "the final rounds")
        rows = browser.find_elements(By.CSS_SELECTOR, "#agents tbody tr")
        shown = [r.find_elements(By.TAG_NAME, "td")[5].text.replace(",", "") for r in rows]
        assert shown == [f"{v:.1f}" for v in result.regret[:, -1]]
        assert text("regret").replace(",", "") == f"{result.average_regret[-1]:.1f}"
        assert {r.get_attribute("data-status") for r in rows} == {"finished"}
        logs = [e for e in browser.get_log("browser") if e["level"] == "SEVERE"
                and "live/events" not in e["message"]]  # the refused token's 403 aside
        assert logs == []
    finally:
        run.close()
