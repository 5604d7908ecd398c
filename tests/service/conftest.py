"""A real coordinator service on loopback, through aiohttp's test server."""

from __future__ import annotations

import pytest
from aiohttp.test_utils import TestClient, TestServer
from service_support import TOKEN, small_plan


@pytest.fixture
async def service_client():
    """``(service, client)`` for a 2-agent RiverSwim run, nobody joined yet."""
    from actorrl.service.server import CoordinatorService

    service = CoordinatorService(small_plan(), TOKEN)
    client = TestClient(TestServer(service.app()))
    await client.start_server()
    yield service, client
    await client.close()
