"""An in-memory fleet of gossip peers: the real protocol code without HTTP."""

from __future__ import annotations

from actorrl.runtime import messages as msg
from actorrl.service.api import Invalid
from actorrl.service.peer import make_peer
from actorrl.service.peer_protocol import Ledger

GRAPH = {0: [1, 2], 1: [0, 2], 2: [0, 1]}


def ledgers(plan, graph=GRAPH):
    urls = {i: {j: f"http://127.0.0.1:{9000 + j}" for j in graph[i]} for i in graph}
    return [Ledger(plan, make_peer(plan, i, urls[i])) for i in range(plan.agents)]


def exchange(fleet, until=lambda fleet: False) -> None:
    """Run the peers' protocol in memory (every peer's clock at the horizon) until
    ``until(fleet)`` or the end of the run."""
    pending: list[tuple[int, int, msg.Message]] = []
    for _ in range(1_000_000):
        if until(fleet):
            return
        for ledger in fleet:
            if not ledger.over:
                ledger.step(ledger.horizon)
            pending += [(ledger.peer.index, dst, m) for dst, m in ledger.peer.outbox]
            ledger.peer.outbox.clear()
            if ledger.peer.synced and not ledger.over:
                ledger.next_epoch()
        if not pending and all(ledger.over for ledger in fleet):
            return
        retry = []
        for src, dst, message in pending:
            try:
                fleet[dst].accept(src, message)
            except Invalid as exc:
                assert exc.status == 425, exc
                retry.append((src, dst, message))
        pending = retry
    raise AssertionError("the in-memory fleet made no end")


