"""Transports carry runtime messages between agents and the coordinator."""

from actorrl.runtime.transport.base import Accounting, Transport
from actorrl.runtime.transport.queue import QueueTransport

__all__ = ["Accounting", "QueueTransport", "Transport"]
