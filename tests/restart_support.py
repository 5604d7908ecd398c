"""Helpers of the in-process restart tests: a :class:`CoordinatorService` served over real
HTTP on loopback, and one that 'dies' at a chosen point (as under SIGKILL)."""

from __future__ import annotations

import asyncio
from collections.abc import Awaitable, Callable

import aiohttp
import msgspec
from aiohttp import web
from service_support import TOKEN

import actorrl.service.remote as remote
from actorrl.service.server import CoordinatorService

Started = Callable[[CoordinatorService, aiohttp.ClientSession, str], Awaitable[None]]
"""Called once the second service serves: ``started(second, session, url)``."""


async def serve(service: CoordinatorService, port: int = 0) -> tuple[web.AppRunner, int]:
    """Serve ``service`` on 127.0.0.1 (``port`` 0: any free one); ``(runner, port)``."""
    runner = web.AppRunner(service.app(), access_log=None, shutdown_timeout=0.5)
    await runner.setup()
    site = web.TCPSite(runner, "127.0.0.1", port)
    await site.start()
    return runner, runner.addresses[0][1]


class Dies(CoordinatorService):
    """A coordinator that 'dies' (as under SIGKILL) when ``kill(self, message)`` is true
    of a posted message (that one is never answered), or right after it saved the cut of
    epoch ``cut_epoch``: it stops at once, and no request is answered or changes anything
    from then on. ``answered`` lists the posted messages it answered, in order."""

    def __init__(self, *args, kill: Callable[[Dies, dict], bool] | None = None,
                 cut_epoch: int | None = None, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.dead = asyncio.Event()
        self.kill = kill
        self.cut_epoch = cut_epoch
        self.answered: list[dict] = []

    async def _hang(self) -> None:
        await asyncio.Event().wait()

    def _die(self) -> None:
        self.dead.set()
        assert self.task is not None
        self.task.cancel()  # the coordinator does nothing more

    def _cut(self, epoch: int, stops: dict[int, float]) -> None:
        super()._cut(epoch, stops)
        if epoch == self.cut_epoch:
            self.dead.set()
            raise asyncio.CancelledError  # no pause goes out

    async def join(self, request: web.Request) -> web.Response:
        if self.dead.is_set():
            await self._hang()
        return await super().join(request)

    async def receive(self, request: web.Request) -> web.Response:
        if self.dead.is_set():
            await self._hang()
        message = msgspec.json.decode(await request.read()).get("message", {})
        if self.kill is not None and self.kill(self, message):
            self._die()
            await self._hang()
        response = await super().receive(request)
        self.answered.append(message)
        return response


async def run_fleet(first: CoordinatorService, second_of: Callable[[], CoordinatorService] | None,
                    *, victim: int | None = None, started: Started | None = None
                    ) -> tuple[CoordinatorService, list]:
    """Serve ``first`` to a fleet of real agent clients (one per agent of its plan); once
    it is dead (a :class:`Dies`), serve ``second_of()`` on the same port and call
    ``started(second, session, url)``; return ``(second, reports)`` (None for ``victim``,
    an agent that goes silent: its client is cancelled at the end). A ``first`` that does
    not die runs the whole run."""
    runner, port = await serve(first)
    url = f"http://127.0.0.1:{port}"
    service = first
    async with aiohttp.ClientSession() as session:
        agents = [asyncio.create_task(remote.run_agent(url, TOKEN, agent=i, retries=25,
                                                       session=session))
                  for i in range(first.plan.agents)]
        fleet = [task for i, task in enumerate(agents) if i != victim]
        try:
            if isinstance(first, Dies):
                await asyncio.wait_for(first.dead.wait(), 120)
                await runner.cleanup()
                assert second_of is not None, "a first service that dies needs a second"
                service = second_of()
                runner, _ = await serve(service, port)
                if started is not None:
                    await started(service, session, url)
            pending = {*fleet, asyncio.ensure_future(service.done.wait())}
            while not service.done.is_set():  # fail as soon as anything fails
                done, pending = await asyncio.wait(pending, timeout=120,
                                                   return_when=asyncio.FIRST_COMPLETED)
                assert done, "the run did not end within 120 s"
                failed = [task.exception() for task in done if task.exception() is not None]
                assert not failed, failed
            assert service.error is None, repr(service.error)
            reports = await asyncio.wait_for(asyncio.gather(*fleet), 60)
        finally:
            for task in agents:
                task.cancel()
            await runner.cleanup()
    assert service.error is None, repr(service.error)
    reports = list(reports)
    if victim is not None:
        reports.insert(victim, None)
    return service, reports
