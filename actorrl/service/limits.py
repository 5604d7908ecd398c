"""The service's limits: concurrent long polls and WebSockets per agent, the rate of join
attempts, and aiohttp's low-level log of malformed requests kept free of their content."""

from __future__ import annotations

import contextlib
import logging
import time
from collections.abc import Iterator

from aiohttp.http_exceptions import HttpProcessingError

from actorrl.service.api import Invalid


class AgentSlots:
    """At most ``per_agent`` concurrent holders of a resource per agent (429 beyond)."""

    def __init__(self, agents: int, per_agent: int, what: str) -> None:
        self.used = [0] * agents
        self.per_agent = per_agent
        self.what = what

    @contextlib.contextmanager
    def hold(self, agent: int) -> Iterator[None]:
        if self.used[agent] >= self.per_agent:
            raise Invalid(429, f"agent {agent} already has {self.per_agent} open {self.what}: "
                               "close one (or wait for it to end) before opening another")
        self.used[agent] += 1
        try:
            yield
        finally:
            self.used[agent] -= 1


class RateLimit:
    """A token bucket: ``burst`` attempts at once, refilled at ``per_second``."""

    def __init__(self, burst: int, per_second: float) -> None:
        self.burst = burst
        self.per_second = per_second
        self.tokens = float(burst)
        self.stamp = time.monotonic()

    def take(self) -> bool:
        """Spend one attempt; False when none is left (the caller answers 429)."""
        now = time.monotonic()
        self.tokens = min(self.burst, self.tokens + (now - self.stamp) * self.per_second)
        self.stamp = now
        if self.tokens < 1.0:
            return False
        self.tokens -= 1.0
        return True


class _BadRequestFilter(logging.Filter):
    """aiohttp logs a malformed request with its exception, which quotes the raw header
    lines (a bearer token among them): log one line naming the error class instead."""

    def filter(self, record: logging.LogRecord) -> bool:
        if record.msg == "Error handling request from %s" and record.exc_info and \
                isinstance(record.exc_info[1], HttpProcessingError):
            error = record.exc_info[1]
            record.msg = "malformed HTTP request from %s refused (%s)"
            given = record.args if isinstance(record.args, tuple) else ()
            record.args = (*(given or ("?",))[:1], type(error).__name__)
            record.exc_info = None
            record.exc_text = None
        return True


_FILTER = _BadRequestFilter()


def quiet_bad_requests() -> None:
    """Install the filter on aiohttp's server logger (once)."""
    logger = logging.getLogger("aiohttp.server")
    if _FILTER not in logger.filters:
        logger.addFilter(_FILTER)
