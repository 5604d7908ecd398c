"""Gossip mode: dist-UCRL with no central server, on a connected peer-to-peer network.

Every peer is an agent that also keeps the aggregated statistics and runs the same
deterministic SYNCHRONIZE + EVI, so all peers hold the same policy. A peer whose step
triggers pauses and floods a sync request; a peer that receives any sync traffic of the
epoch pauses at its arrival (per-hop ``latency`` h: a peer ``d`` hops from the trigger
pauses at ``tau* + d h``) and forwards it; once paused, a peer floods its counts delta,
and it synchronises once it holds all M deltas. Messages carry ``(epoch, origin, kind)``
ids and are de-duplicated. ``broadcast="spanning-tree"`` instead sends requests along a
breadth-first tree and aggregates counts up to its root and back down (O(M) messages).

The :class:`GossipDriver` is the simulated network and clock, not a server: it lets the
peers run tentative steps in windows of simulated time and hands them the network's
deliveries in time order, exactly as the central runtime's coordinator runs windows.
The exchange of counts takes no simulated time in the semantics (as the central
uploads); its delivery times only measure each round's latency. The driver and the
network count time in ticks of the run's :class:`~actorrl.runtime.clock.TimeGrid`
(exact for constant speeds); a triggering step that completes exactly at the horizon
makes no request.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from actorrl.learn import registry
from actorrl.learn.pooled import PooledCounts, PooledSamples
from actorrl.learn.registry import Learner
from actorrl.result import policy_dtype
from actorrl.runtime import messages as msg
from actorrl.runtime.agent import AgentCore
from actorrl.runtime.clock import TimeGrid
from actorrl.runtime.network import SimulatedNetwork
from actorrl.topology import Topology

FLOOD = "flood"
TREE = "spanning-tree"
BROADCASTS = (FLOOD, TREE)


class Aggregate(msg.Message, frozen=True):
    """Spanning tree: the summed counts of a subtree (up) or of everybody (down)."""

    KIND = "aggregate"
    epoch: int
    sender: int
    down: bool
    steps: int
    transitions: msg.Rows
    pairs: msg.Pairs
    reward_sums: msg.Times


Traffic = msg.SyncRequest | msg.Counts | Aggregate
"""What peers send each other."""


class Peer(AgentCore, PooledSamples):
    """A gossip peer: an agent that floods, aggregates and synchronises by itself."""

    def __init__(self, *args, neighbors: tuple[int, ...], parent: int, children: list[int],
                 agents: int, broadcast: str, max_evi_iterations: int, learner: Learner,
                 learner_params: dict[str, float], horizon: float = math.inf,
                 **kwargs) -> None:
        super().__init__(*args, **kwargs)
        # a trigger at the horizon (simulated time) makes no request
        self.horizon_ticks = math.inf if math.isinf(horizon) else self.grid.ticks(horizon)
        self.neighbors = neighbors
        self.parent = parent
        self.children = children
        self.agents = agents
        self.broadcast = broadcast
        self.max_evi_iterations = max_evi_iterations
        self.learner = learner
        self.learner_params = learner_params
        self.counts = PooledCounts(self.env.offsets, self.env.next_states, self.env.n_states,
                                   self.env.n_actions)
        self.policies: list[np.ndarray] = []
        self.outbox: list[tuple[int, msg.Message]] = []  # Traffic, or a service's own
        self.members = set(range(agents))  # the peers this one believes alive
        self.alive = True
        self._new_epoch(0)

    # -- epoch state ------------------------------------------------------------------------
    def _new_epoch(self, epoch: int) -> None:
        self.stop: float | None = None
        self.seen: set[tuple[int, int, str]] = set()
        self.deltas: dict[int, msg.Counts] = {}
        self.up: dict[int, Aggregate] = {}
        self.synced = False
        self.sync_epoch = epoch

    def crash(self, now: float) -> None:
        """Stop for good at ``now``: steps after it never happen, nothing is sent again."""
        if self.stop is None:
            self.cut(now)
            self.stop = now
        self.alive = False
        self.outbox.clear()

    def declare_dead(self, dead: set[int]) -> None:
        """Peers whose counts never came are out: the fleet goes on with the others."""
        self.members -= dead
        self.agents = len(self.members)
        self.trigger_scale = self.agents
        self._complete()

    def _complete(self) -> None:
        if not self.synced and self.stop is not None and self.members <= set(self.deltas):
            for origin in sorted(self.deltas):
                self._merge(self.deltas[origin])
            self.synced = True

    def synchronize(self) -> None:
        """Run SYNCHRONIZE on the aggregated data and start the next epoch."""
        policy, iterations = self.learner.run(
            self.transitions, self.reward_sums, self.agents, self.total,
            self.seed, len(self.policies), self.max_evi_iterations,
            self.learner_params, counts=self.counts)
        self.policies.append(policy.astype(policy_dtype(self.env.n_actions)))  # compact
        self.evi_iterations = iterations
        self.begin_epoch(len(self.policies) - 1, policy, self.counts.visits.copy())

    @property
    def tree(self) -> bool:
        return self.broadcast == TREE

    def _links(self, exclude: int = -1) -> list[int]:
        if self.tree:
            links = ([self.parent] if self.parent >= 0 else []) + self.children
        else:
            links = list(self.neighbors)
        return [v for v in links if v != exclude]

    # -- events ------------------------------------------------------------------------------
    def emit_trigger(self, now: float) -> None:
        """This peer's own triggering step completed at ``now`` (before any pause)."""
        if self.stop is None:
            self._pause(now)

    def receive(self, src: int, message: Traffic, now: float) -> None:
        """Handle one delivery from neighbour ``src`` at simulated time ``now``."""
        if message.epoch != self.epoch:
            raise RuntimeError(f"peer {self.index} got epoch {message.epoch} traffic in "
                               f"epoch {self.epoch}")
        key = _identity(message)
        if key in self.seen:
            return
        self.seen.add(key)
        if self.stop is None:
            self._pause(now)
        if isinstance(message, msg.SyncRequest):
            self._forward(message, exclude=src)
        elif isinstance(message, msg.Counts):
            self.deltas[message.agent] = message
            self._forward(message, exclude=src)
            self._complete()
        elif isinstance(message, Aggregate):
            if message.down:
                self._merge(message)
                self._forward(message, exclude=src)
                self.synced = True
            else:
                self.up[message.sender] = message
                self._convergecast()

    def _pause(self, now: float) -> None:
        self.stop = now
        kept, own, _ = self.cut_and_take(now)
        # it requested the sync (a kept trigger has a time)
        if kept and self.trigger_time is not None and self.trigger_time < self.horizon_ticks:
            request = self.sync_request()
            self.seen.add(_identity(request))
            self._forward(request)
        if self.tree:
            self.own = own
            self._convergecast()
        else:
            self.deltas[self.index] = own
            self.seen.add(_identity(own))
            self._forward(own)
            self._complete()

    def _convergecast(self) -> None:
        if self.stop is None or len(self.up) < len(self.children):
            return
        own = self.own
        rows = np.zeros_like(self.transitions)
        sums = np.zeros_like(self.reward_sums)
        steps = own.steps
        msg.add_counts(own, rows, sums)
        for part in self.up.values():
            msg.add_counts(part, rows, sums)
            steps += part.steps
        total = _aggregate(self.epoch, self.index, self.parent < 0, steps, rows, sums)
        if self.parent >= 0:
            self.outbox.append((self.parent, total))
        else:  # the root: everybody's counts
            self._merge(total)
            self.synced = True
            self.seen.add(_identity(total))
            self._forward(total)

    def _merge(self, counts: msg.Counts | Aggregate) -> None:
        self.counts.add(*msg.count_arrays(counts), counts.steps)

    def _forward(self, message: Traffic, exclude: int = -1) -> None:
        for v in self._links(exclude):
            if isinstance(message, Aggregate) and self.tree and v == self.parent:
                continue  # the total only travels down
            self.outbox.append((v, message))


def _digest(peer: Peer) -> str:
    """A fingerprint of everything a peer learnt: its policies and aggregated counts."""
    import hashlib

    h = hashlib.sha256()
    for policy in peer.policies:
        h.update(np.ascontiguousarray(policy, dtype=np.int64).tobytes())  # any stored dtype
    h.update(peer.transitions.tobytes())
    h.update(peer.reward_sums.tobytes())
    return h.hexdigest()


def _identity(message: Traffic) -> tuple[int, int, str]:
    if isinstance(message, Aggregate):
        origin = -1 if message.down else message.sender
    else:
        origin = message.agent
    return (message.epoch, origin, message.KIND)


def _aggregate(epoch, sender, down, steps, transitions, reward_sums) -> Aggregate:
    from actorrl.kernels.chunk import take_sparse

    rows, pairs, sums, _ = take_sparse(transitions.copy(), reward_sums.copy())
    return Aggregate(epoch, sender, down, steps, rows, pairs, sums)


@dataclass
class GossipLog:
    sync_times: list[float] = field(default_factory=list)
    sync_samples: list[int] = field(default_factory=list)
    round_latency: list[float] = field(default_factory=list)
    evi_iterations: list[int] = field(default_factory=list)
    agree: bool = True
    reports: list[msg.Report] = field(default_factory=list)
    failures: list[dict] = field(default_factory=list)


class GossipDriver:
    """Simulated time and the network for a set of peers (no protocol logic of its own)."""

    def __init__(self, peers: list[Peer], topology: Topology, network: SimulatedNetwork,
                 horizon: float, grid: TimeGrid) -> None:
        self.peers = peers
        self.topology = topology
        self.network = network
        self.grid = grid
        self.horizon = grid.ticks(horizon)
        self.crash_at = {i: grid.ticks(t) for i, t in network.faults.crashes}
        self.log = GossipLog()

    def run(self) -> GossipLog:
        for peer in self.peers:
            peer.synchronize()
        self.log.sync_times.append(0.0)
        self.log.sync_samples.append(0)
        self.log.evi_iterations.append(self.peers[0].evi_iterations)
        start, length = 0.0, self.grid.ticks(1.0)
        while True:
            end = self._epoch(start, length)
            if end is None:
                return self.log
            length = max(end - start, self.grid.min_window)
            start = end

    def _epoch(self, start: float, length: float) -> float | None:
        T = self.horizon
        peers = self.peers
        window = max(2.0 * length, self.grid.min_window)
        until = min(T, start + window)
        emitted: set[int] = set()
        self.last_delivery = start
        while True:
            for peer in peers:
                if peer.stop is None:
                    peer.advance(min(until, self.crash_at.get(peer.index, math.inf)))
            # own triggers before T and crashes (a trigger first at a tie), then deliveries
            local = sorted(
                [(p.trigger_time, 0, p.index) for p in peers
                 if p.trigger_time is not None and p.trigger_time < T
                 and p.index not in emitted]
                # a paused peer's crash time lies in a later epoch of its own steps
                + [(t, 1, i) for i, t in self.crash_at.items()
                   if peers[i].alive and peers[i].stop is None and t <= until]
            )
            while True:
                head = local[0] if local else (math.inf, 0, -1)
                now = min(head[0], self.network.peek_time())
                if now > until:
                    break
                if head[0] <= self.network.peek_time():
                    local.pop(0)
                    if head[1] == 0:
                        emitted.add(head[2])
                        self._run(peers[head[2]], now, None)
                    elif peers[head[2]].stop is None:
                        self._crash(peers[head[2]], now)
                else:
                    event = self.network.pop()
                    if event is not None:
                        self._run(peers[event.dst], event.time, event)
            if all(p.stop is not None for p in peers):
                break
            if until >= T:
                self._finish()
                return None
            window *= 2.0
            until = min(T, until + window)
        live = [p for p in peers if p.alive]
        stops = [p.stop for p in live if p.stop is not None]  # all: the loop ended so
        end = max(stops)
        if end >= T:
            self._finish()
            return None
        # the counts exchange: no simulated time in the semantics; deliveries measure latency
        while not all(p.synced for p in live):
            event = self.network.pop()
            if event is None:
                self._detect_failures(live, max(end, self.last_delivery))
                continue
            self._run(peers[event.dst], event.time, event)
        last = max(end, self.last_delivery)  # the last counts delivery of the round
        self._drain()
        for peer in live:
            peer.synchronize()
            peer._new_epoch(peer.epoch)
        first = live[0]
        self.log.agree &= all(
            np.array_equal(p.policies[-1], first.policies[-1])
            and np.array_equal(p.transitions, first.transitions)
            and np.array_equal(p.reward_sums, first.reward_sums)
            for p in live
        )
        self.log.sync_times.append(self.grid.time(end))
        self.log.sync_samples.append(first.total)
        self.log.round_latency.append(self.grid.time(last - min(stops)))
        self.log.evi_iterations.append(first.evi_iterations)
        return end

    def _crash(self, peer: Peer, now: float) -> None:
        peer.crash(now)
        self.network.dead.add(peer.index)

    def _detect_failures(self, live: list[Peer], last: float) -> None:
        """Nothing more is in flight and some counts never came: their senders are dead."""
        missing = set().union(*(p.members - set(p.deltas) for p in live if not p.synced))
        if not missing or any(i in missing for i in (p.index for p in live)):
            raise RuntimeError("gossip round stalled: a live peer's counts never arrived")
        grid = self.grid
        detected = grid.time(last + grid.ticks(self.network.faults.peer_timeout))
        for peer in live:
            peer.declare_dead(missing)
        crashes = dict(self.network.faults.crashes)
        for i in sorted(missing):
            self.log.failures.append({"peer": i, "crashed_at": crashes.get(i),
                                      "detected_at": detected,
                                      "epoch": live[0].epoch})

    def _run(self, peer: Peer, now: float, event) -> None:
        if event is not None:
            self.last_delivery = max(self.last_delivery, event.time)
        if not peer.alive:
            return
        if event is None:
            peer.emit_trigger(now)
        else:
            peer.receive(event.src, event.message, now)
        for dst, message in peer.outbox:
            self.network.send(peer.index, dst, message, now)
        peer.outbox.clear()

    def _drain(self) -> None:
        """Deliver what is still in flight of this epoch (forwarded copies, acks)."""
        while True:
            event = self.network.pop()
            if event is None:
                return
            self._run(self.peers[event.dst], event.time, event)

    def _finish(self) -> None:
        """The run ends: peers not paused keep their steps up to the horizon."""
        T = self.horizon
        for peer in self.peers:
            if peer.stop is None and peer.index in self.crash_at:
                peer.advance(self.crash_at[peer.index])
                self._crash(peer, self.crash_at[peer.index])
            if peer.stop is None:
                peer.advance(T)
                # a request sent before the horizon counts even if no sync can follow it
                if peer.cut(T) and peer.trigger_time is not None and peer.trigger_time < T:
                    peer.sync_request()
        self.log.reports = [peer.finish() for peer in self.peers]


def simulate_gossip(mdp, *, agents, horizon, seed, durations, latency, n_checkpoints, gain,
                    max_evi_iterations, topology, broadcast, faults, algorithm="dist-ucrl",
                    learner="paper", learner_params=None):
    """Run gossip mode (arguments validated) and wrap it as a SimulationResult."""
    from actorrl.result import SimulationResult, checkpoint_times
    from actorrl.runtime.agent import Environment
    from actorrl.runtime.transport.base import Accounting

    speeds = durations.speeds_for(agents)
    grid = TimeGrid.build(
        durations.kind == "constant", speeds, horizon,
        (latency, faults.jitter, faults.retransmit_after or 0.0, faults.peer_timeout,
         *(t for _, t in faults.crashes)))
    env = Environment.build(mdp.transitions, mdp.rewards, mdp.initial,
                            mdp.deterministic_rewards, gain)
    checkpoints = checkpoint_times(horizon, n_checkpoints)
    checkpoint_ticks = grid.ticks_of(checkpoints)  # read only: the peers share them
    parent, children = topology.spanning_tree(0)
    peers = [
        Peer(i, env, seed, durations.kind_code, float(speeds[i]), durations.sigma,
             agents, 1, checkpoint_ticks, neighbors=topology.neighbors[i],
             parent=parent[i], children=children[i], agents=agents, broadcast=broadcast,
             max_evi_iterations=max_evi_iterations, learner=registry.get(learner),
             learner_params=registry.get(learner).resolve(learner_params), horizon=horizon,
             grid=grid)
        for i in range(agents)
    ]
    accounting = Accounting()
    network = SimulatedNetwork(grid.ticks(latency), faults, accounting, grid)
    log = GossipDriver(peers, topology, network, float(horizon), grid).run()
    reports = log.reports
    return SimulationResult(
        algorithm=algorithm, engine="actors", mode="gossip", agents=agents,
        horizon=float(horizon), seed=seed, n_states=mdp.n_states, n_actions=mdp.n_actions,
        optimal_gain=gain, checkpoints=checkpoints,
        regret=np.array([r.regret for r in reports]),
        pseudo_regret=np.array([r.pseudo_regret for r in reports]),
        sync_times=np.array(log.sync_times),
        sync_samples=np.array(log.sync_samples, dtype=np.int64),
        policies=np.array(next(p for p in peers if p.alive).policies,
                          dtype=policy_dtype(mdp.n_actions)).reshape(-1, mdp.n_states),
        steps=np.array([r.steps for r in reports], dtype=np.int64),
        triggers=np.array([r.triggers for r in reports], dtype=np.int64),
        evi_iterations=np.array(log.evi_iterations, dtype=np.int64),
        messages=dict(accounting.messages), bytes=dict(accounting.bytes),
        wasted_steps=sum(r.wasted_steps for r in reports), speeds=speeds,
        ticks_per_unit=grid.per_unit if grid.exact else 0, learner=learner,
        learner_params=registry.get(learner).resolve(learner_params),
        details={"topology": topology.name, "broadcast": broadcast,
                 "round_latency": np.array(log.round_latency), "policies_agree": log.agree,
                 "failures": log.failures,
                 "peer_digests": [_digest(p) for p in peers], **network.stats},
    )
