"""The live fleet page of ``actorrl serve``: the fleet's state, fed by the service's hooks,
and the routes that show it.

:class:`FleetMonitor` keeps what a person watching a served run wants to see: each
agent's joins, losses and replacements, its committed steps and uploaded rewards, the
furthest simulated time it reported and when it was last heard from; the epoch, the
rounds against simulated time, the round latency (wall seconds from a cut to the next
policy) and each agent's realized regret ``gain * steps_i - rewards_i`` at every sync.

Routes: ``GET /live`` (the page) and its two assets are public: they hold no data. The
data stream ``GET /live/events`` (server-sent events, one ``fleet`` event per change, at
most every :data:`PUSH_INTERVAL` seconds) sits behind the service's bearer token like
every other route; the page sends the token it reads from the URL fragment
``#token=...`` (which browsers never send to a server) or asks for it.
"""

from __future__ import annotations

import asyncio
import contextlib
import time
from importlib import resources

import msgspec
import numpy as np
from aiohttp import web

from actorrl.runtime import messages as msg
from actorrl.runtime.coordinator import Coordinator
from actorrl.runtime.plan import RunPlan

PAGE = "/live"
STREAM = "/live/events"
ASSETS = {"live.js": "text/javascript", "live.css": "text/css"}
PUBLIC = frozenset({PAGE, *(f"{PAGE}/{name}" for name in ASSETS)})  # no token needed
ROUTES = frozenset({PAGE, STREAM, PAGE + "/{name}"})  # for people, not the agents' API
PUSH_INTERVAL = 0.25  # seconds between two pushes of one stream, at least
KEEPALIVE = 15.0  # seconds of silence after which a stream sends a comment line
MAX_POINTS = 500  # points per chart series sent to the page (evenly thinned)


class FleetMonitor:
    """A served run's fleet as the page shows it, kept up to date by the service's hooks:
    :meth:`joined`, :meth:`received` (every accepted agent message) and :meth:`synced`.

    ``resumed``: the service took over a previous coordinator's state, so the uploads
    before the restart are not known here and the regret figures are withheld (as they
    are if ever the uploads seen here are not what the coordinator pooled at a sync).
    """

    def __init__(self, plan: RunPlan, coordinator: Coordinator, resumed: bool = False) -> None:
        m = plan.agents
        self.plan = plan
        self.coordinator = coordinator
        self.regret_known = not resumed  # see synced()
        self.joins = [0] * m
        self.replacements = [0] * m  # slots taken over by a new process (the agent's died)
        self.steps = np.zeros(m, dtype=np.int64)  # committed: the uploaded counts' steps
        self.rewards = np.zeros(m)  # the uploaded counts' reward sums
        self.time = np.zeros(m)  # the furthest simulated time each agent reported
        self.last_contact: list[float | None] = [None] * m
        self.reports: dict[int, msg.Report] = {}
        self.sync_steps: list[np.ndarray] = []  # per-agent committed steps at each sync
        self.sync_rewards: list[np.ndarray] = []  # per-agent uploaded rewards at each sync
        self.sync_mean_regret: list[float] = []  # over the agents not lost, at each sync
        self.round_seconds: list[float] = []
        self._changed = asyncio.Event()

    # -- hooks -----------------------------------------------------------------------------
    def joined(self, agent: int, takeover: bool = False) -> None:
        """Agent ``agent`` joined (again: a reconnection; ``takeover``: a new process took
        the slot of the agent, whose process died)."""
        self.replacements[agent] += takeover
        self.joins[agent] += 1
        self._contact(agent)

    def received(self, agent: int, message: msg.Message) -> None:
        """An agent message the service accepted (not a duplicate) and queued."""
        if isinstance(message, msg.Counts):
            self.steps[agent] += message.steps
            self.rewards[agent] += float(sum(message.reward_sums))
        elif isinstance(message, msg.Progress | msg.SyncRequest):
            self.time[agent] = max(self.time[agent], message.time)
        elif isinstance(message, msg.Report):
            self.reports[agent] = message
            self.time[agent] = self.plan.horizon
        self._contact(agent)

    def synced(self, round_seconds: list[float]) -> None:
        """The coordinator synchronised; ``round_seconds`` is the service's list of round
        latencies (wall seconds from each cut to its policy) so far."""
        # at a sync the coordinator has pooled exactly the uploads accepted so far
        self.regret_known = self.regret_known and \
            int(self.steps.sum()) == int(self.coordinator.total)
        self.sync_steps.append(self.steps.copy())
        self.sync_rewards.append(self.rewards.copy())
        regret = self.plan.gain * self.steps - self.rewards
        self.sync_mean_regret.append(float(regret[self._alive()].mean()))
        self.round_seconds = round_seconds
        self._notify()

    # -- figures ---------------------------------------------------------------------------
    def regret_at_syncs(self) -> np.ndarray:
        """Each agent's realized regret ``gain * steps_i - rewards_i`` of its committed
        steps at every sync so far, shape ``(syncs, M)``."""
        if not self.sync_steps:
            return np.zeros((0, self.plan.agents))
        return self.plan.gain * np.array(self.sync_steps) - np.array(self.sync_rewards)

    def regret_now(self) -> np.ndarray:
        """Each agent's realized regret so far: at the end of the run its report's (at the
        horizon), before that the one of its committed steps."""
        regret = self.plan.gain * self.steps - self.rewards
        for agent, report in self.reports.items():
            regret[agent] = report.regret[-1]
        return regret

    def status(self, agent: int) -> str:
        """``waiting``, ``running``, ``rejoined``, ``replaced``, ``lost`` or ``finished``."""
        if not self.joins[agent]:
            return "waiting"
        if agent in self.reports:
            return "finished"
        if self._losses(agent):
            return "lost"
        if self.replacements[agent]:
            return "replaced"
        return "rejoined" if self.joins[agent] > 1 else "running"

    def snapshot(self, state: str) -> dict:
        """Everything the page shows, as plain data; ``state`` is the run's (``waiting``,
        ``running``, ``finished`` or ``failed``)."""
        plan, log = self.plan, self.coordinator.log
        known = self.regret_known
        regret = self.regret_now()
        steps = self.steps.copy()
        for agent, report in self.reports.items():
            steps[agent] = report.steps
        agents = [{"agent": i, "status": self.status(i), "joins": self.joins[i],
                   "replacements": self.replacements[i], "steps": int(steps[i]),
                   "time": float(self.time[i]), "last_contact": self.last_contact[i],
                   "regret": float(regret[i]) if known else None}
                  for i in range(plan.agents)]
        statuses = [a["status"] for a in agents]
        times = list(log.times)
        live = self._alive()
        regret_series = list(zip(times, self.sync_mean_regret, strict=False)) if known else []
        if known and self.reports and len(self.reports) == len(live):
            regret_series.append((plan.horizon, float(regret[live].mean())))
        latency = np.array(self.round_seconds, dtype=float)
        return {
            "state": state,
            "run": {"algorithm": plan.algorithm, "agents": plan.agents, "seed": plan.seed,
                    "horizon": plan.horizon, "gain": plan.gain},
            "epoch": self.coordinator.epoch,
            "rounds": len(times),
            "sync_time": times[-1] if times else 0.0,
            "samples": int(self.coordinator.total),
            "regret_known": known,
            "mean_regret": float(regret[live].mean()) if known else None,
            "fleet": {"joined": sum(1 for j in self.joins if j),
                      "lost": statuses.count("lost"),
                      "replaced": sum(1 for r in self.replacements if r),
                      "finished": statuses.count("finished")},
            "round_seconds": {
                "count": int(latency.size),
                "last": float(latency[-1]) if latency.size else None,
                "p50": float(np.percentile(latency, 50)) if latency.size else None,
                "p95": float(np.percentile(latency, 95)) if latency.size else None,
            },
            "series": {"rounds": _thin([(t, k + 1) for k, t in enumerate(times)]),
                       "regret": _thin(regret_series),
                       "latency": _thin(list(enumerate(self.round_seconds, start=1)))},
            "agents": agents,
            "server_time": time.time(),
        }

    async def next_change(self) -> None:
        """Return at the next change."""
        await self._changed.wait()

    # -- helpers ---------------------------------------------------------------------------
    def _alive(self) -> list[int]:
        """The agents not lost now (all of them if every one is)."""
        return [i for i in range(self.plan.agents) if self.status(i) != "lost"] \
            or list(range(self.plan.agents))

    def _losses(self, agent: int) -> int:
        return sum(1 for entry in self.coordinator.log.lost if entry["agent"] == agent)

    def _contact(self, agent: int) -> None:
        self.last_contact[agent] = time.time()
        self._notify()

    def _notify(self) -> None:
        event, self._changed = self._changed, asyncio.Event()
        event.set()


def _thin(points: list) -> list:
    """At most :data:`MAX_POINTS` of ``points``, evenly spaced, the first and last kept."""
    if len(points) <= MAX_POINTS:
        return [list(p) for p in points]
    keep = np.unique(np.linspace(0, len(points) - 1, MAX_POINTS).round().astype(int))
    return [list(points[k]) for k in keep]


# -- routes ----------------------------------------------------------------------------------
def add_routes(app: web.Application, service) -> None:
    """Register the page, its assets and the stream of ``service`` (a
    :class:`~actorrl.service.server.CoordinatorService`) on ``app``."""
    stopping = asyncio.Event()

    async def page(request: web.Request) -> web.Response:
        return _asset("live.html", "text/html")

    async def asset(request: web.Request) -> web.Response:
        name = request.match_info["name"]
        if name not in ASSETS:
            raise web.HTTPNotFound(text=f"no asset {name!r}: the page has "
                                        f"{', '.join(sorted(ASSETS))}")
        return _asset(name, ASSETS[name])

    async def stream(request: web.Request) -> web.StreamResponse:
        monitor: FleetMonitor = service.live
        response = web.StreamResponse(headers={"Content-Type": "text/event-stream",
                                               "Cache-Control": "no-store",
                                               "X-Accel-Buffering": "no"})
        await response.prepare(request)
        with contextlib.suppress(ConnectionError):  # the page went away
            while True:
                snapshot = monitor.snapshot(_run_state(service))
                await response.write(b"event: fleet\ndata: " + msgspec.json.encode(snapshot)
                                     + b"\n\n")
                if snapshot["state"] in ("finished", "failed") or stopping.is_set():
                    break
                await asyncio.sleep(PUSH_INTERVAL)
                while not await _first(KEEPALIVE, monitor.next_change(), service.done.wait(),
                                       stopping.wait()):
                    await response.write(b": keepalive\n\n")
            await response.write_eof()
        return response

    async def stop_streams(app: web.Application) -> None:
        stopping.set()

    app.on_shutdown.append(stop_streams)
    app.add_routes([web.get(PAGE, page), web.get(STREAM, stream),
                    web.get(PAGE + "/{name}", asset)])


async def _first(timeout: float, *waits) -> bool:
    """Wait for the first of ``waits`` (coroutines) to end, at most ``timeout`` seconds;
    whether one did."""
    tasks = [asyncio.ensure_future(w) for w in waits]
    try:
        done, _ = await asyncio.wait(tasks, timeout=timeout,
                                     return_when=asyncio.FIRST_COMPLETED)
    finally:
        for task in tasks:
            task.cancel()
    return bool(done)


def _run_state(service) -> str:
    if service.error is not None:
        return "failed"
    if service.done.is_set():
        return "finished"
    return "running" if service.task is not None else "waiting"


def _asset(name: str, content_type: str) -> web.Response:
    body = resources.files("actorrl.service").joinpath("static", name).read_bytes()
    return web.Response(body=body, content_type=content_type, charset="utf-8",
                        headers={"Cache-Control": "no-cache"})
