"""The exact protocol of gossip peers over HTTP: where an epoch's pause falls, and what a
peer accepts from its neighbours.

A peer cannot see the others' steps on the wall clock. To pause exactly where the
simulated gossip mode pauses with zero latency (at ``tau*``, the earliest triggering
step of the epoch, ties included), every peer floods :class:`Reached` reports: "my first
trigger of epoch ``k`` completes at ``t``", or "none of my steps of epoch ``k`` completing
by ``x`` triggered". Once every peer has reported a trigger or a bound at or beyond the
earliest reported trigger, that trigger is ``tau*``: every peer computes the same from
the same reports, cuts there, floods its counts (and its ``SyncRequest`` if its trigger
is kept) and synchronises once it holds all M deltas. When every peer reports the horizon
without a trigger before it, the run is over.

:class:`Ledger` holds a peer's view of the epoch and of every peer's clock and position;
it checks each message before it touches any state (:class:`~actorrl.service.api.Invalid`
with the HTTP status: 409 a contradiction or an epoch the protocol cannot produce, 422
content that no peer of this run could send, 425 too early: retry) and applies it.

The ledger counts time in ticks of the run's :class:`~actorrl.runtime.clock.TimeGrid`, as
the peer does: with constant durations every step takes exactly ``grid.step(speed)``
ticks, so every completion, ``tau*`` and step count it checks is exact. Messages and
snapshots carry simulated times ``grid.time(ticks)``; a received time is mapped back to
its tick exactly (:meth:`~actorrl.runtime.clock.TimeGrid.ticks`), and a time off the
grid is refused (422).
"""

from __future__ import annotations

import contextlib
import math

import msgspec
import numba as nb
import numpy as np

from actorrl.kernels.chunk import STATE, STEP, duration
from actorrl.kernels.step import initial_state
from actorrl.result import policy_dtype
from actorrl.runtime import messages as msg
from actorrl.runtime.clock import TimeGrid
from actorrl.runtime.gossip import Peer
from actorrl.runtime.plan import RunPlan
from actorrl.service.api import Invalid, check_counts


class Reached(msg.Message, frozen=True):
    """Peer ``agent`` in epoch ``epoch``: no step completing by ``time`` triggered, or
    (``trigger`` set, equal to ``time``) its first trigger of the epoch completed then."""

    KIND = "reached"
    PROTOCOL = False
    epoch: int
    agent: int
    time: float
    trigger: float | None = None


GossipMessage = Reached | msg.SyncRequest | msg.Counts
UNIT_GRID = TimeGrid()
"""One tick per time unit (a :class:`Round`'s default: its ticks are its times)."""


class Snapshot(msgspec.Struct, frozen=True):
    """A peer's history and current epoch, from which a lost neighbour is restored (its
    times, ``sync_times`` and ``clock``, in simulated time)."""

    epoch: int
    sync_times: list[float]
    policies: list[list[int]]
    visits: list[list[list[int]]]
    transitions: list[list[list[int]]]
    reward_sums: list[list[float]]
    total: int
    steps: list[int]
    clock: list[float]
    state: list[int]
    messages: list[GossipMessage]


@nb.njit(cache=True)
def _completions(kind, step_ticks, speed, sigma, seed, agent, step, time, until):
    """Agent ``agent``'s steps after ``step`` (completed at tick ``time``) that complete by
    ``until``: the last step number and its completion tick."""
    while True:
        completion = time + duration(kind, step_ticks, speed, sigma, seed, agent, step + 1)
        if completion > until:
            return step, time
        step += 1
        time = completion


@nb.njit(cache=True)
def _clock_after(kind, step_ticks, speed, sigma, seed, agent, step, time, count):
    """The completion tick of agent ``agent``'s step ``step + count``."""
    for n in range(step + 1, step + count + 1):
        time += duration(kind, step_ticks, speed, sigma, seed, agent, n)
    return time


class Round:
    """The :class:`Reached` reports of one epoch, which decide its pause; their times,
    ``start`` and ``horizon`` are ticks of ``grid`` (its times name them in errors)."""

    def __init__(self, epoch: int, start: float, agents: int, horizon: float,
                 grid: TimeGrid = UNIT_GRID) -> None:
        self.epoch = epoch
        self.start = start
        self.horizon = horizon
        self.grid = grid
        self.bound = [-math.inf] * agents
        self.trigger: list[float | None] = [None] * agents

    def check(self, report: Reached) -> bool:
        """Whether ``report`` is new (False: a duplicate); raise :class:`Invalid`."""
        o, x, t = report.agent, report.time, report.trigger
        time = self.grid.time
        start, horizon = time(self.start), time(self.horizon)
        if not self.start <= x <= self.horizon:
            raise Invalid(422, f"reached time {time(x)} is outside [{start}, {horizon}] "
                               f"(epoch {self.epoch} starts at {start})")
        if t is not None and not (t == x and self.start < t < self.horizon):
            raise Invalid(422, f"a trigger must equal the reached time and lie in "
                               f"({start}, {horizon}), got time {time(x)}, trigger {time(t)}")
        known = self.trigger[o]
        if t is not None:
            if known is not None and known != t:
                raise Invalid(409, f"peer {o} already reported its epoch {self.epoch} "
                                   f"trigger at {time(known)}, not {time(t)}")
            if known is None and self.bound[o] >= t:
                raise Invalid(409, f"peer {o} reported no trigger through "
                                   f"{time(self.bound[o])} in epoch {self.epoch}: a trigger "
                                   f"at {time(t)} contradicts it")
            return known is None
        if known is not None:
            if x >= known:
                raise Invalid(409, f"peer {o} triggered at {time(known)} in epoch "
                                   f"{self.epoch}: no trigger through {time(x)} contradicts it")
            return False
        return x > self.bound[o]

    def record(self, report: Reached) -> None:
        if report.trigger is not None:
            self.trigger[report.agent] = report.trigger
        else:
            self.bound[report.agent] = max(self.bound[report.agent], report.time)

    def candidate(self) -> float:
        """The earliest reported trigger (the horizon if none)."""
        return min((t for t in self.trigger if t is not None), default=self.horizon)

    def decision(self) -> float | None:
        """``tau*`` (the horizon: the run ends) once every peer's reports fix it."""
        first = self.candidate()
        if all(t is not None or b >= first for t, b in zip(self.trigger, self.bound,
                                                           strict=True)):
            return first
        return None


class Ledger:
    """Peer ``peer``'s view of the run: the epoch's reports and every peer's steps, clock
    and state at the epoch's start; every incoming message is checked against it. Its
    times (``horizon``, ``clock``, ``tau``, ``sync_times``, ...) are ticks of ``grid``."""

    def __init__(self, plan: RunPlan, peer: Peer) -> None:
        self.plan = plan
        self.peer = peer
        self.grid = peer.grid
        self.agents = plan.agents
        self.horizon = peer.horizon_ticks
        env = peer.env
        self.steps = [0] * plan.agents
        self.clock = [0.0] * plan.agents
        self.state = [int(initial_state(env.initial_cdf, plan.seed, o))
                      for o in range(plan.agents)]
        self.epoch = 0
        self.round = Round(0, 0.0, plan.agents, self.horizon, self.grid)
        self.following: Round | None = None  # the next epoch's reports, once tau* is fixed
        self.tau: float | None = None
        self.accepted: dict[int, msg.Counts] = {}
        self.requests: set[int] = set()
        self.sync_times: list[float] = []
        self.over = False
        self.advanced = 0.0  # this peer's steps are final up to here (no trigger)
        self.reported = -math.inf
        self.visits = [peer.epoch_start.copy()]  # N_k of every epoch so far
        self.previous: list[GossipMessage] = []  # the last synced epoch's requests, counts
        self._mark_start()

    def _mark_start(self) -> None:
        """The pooled statistics at the epoch's start (a snapshot's consistent state)."""
        peer = self.peer
        self.pooled = (peer.transitions.copy(), peer.reward_sums.copy(), peer.total)
        self.origins = (list(self.steps), list(self.clock), list(self.state))

    @property
    def pause(self) -> float:
        """``tau*``, the tick of this epoch's pause (once fixed)."""
        if self.tau is None:
            raise RuntimeError(f"peer {self.peer.index} has not fixed epoch {self.epoch}'s "
                               "pause")
        return self.tau

    # -- this peer's own progress ----------------------------------------------------------
    def step(self, now: float) -> None:
        """Advance this peer's steps to ``now`` (wall clock, as simulated time) and report
        what the others need to fix the pause."""
        if self.tau is not None or self.round.trigger[self.peer.index] is not None:
            return
        horizon = self.horizon
        self._advance(min(self.grid.floor(min(now, self.plan.horizon)),
                          self.round.candidate()))
        trigger = self._own_trigger()
        if trigger is not None:
            self._report(Reached(self.epoch, self.peer.index, trigger, trigger))
        elif self.reported < self.advanced and self.advanced >= min(self.round.candidate(),
                                                                    horizon):
            self._report(Reached(self.epoch, self.peer.index, self.advanced))

    def _advance(self, until: float) -> None:
        """Tentative steps up to ``until``; ``advanced``: no trigger through it."""
        peer = self.peer
        if until > self.advanced and peer.trigger_time is None:
            peer.advance(until)
            if peer.trigger_time is None:
                self.advanced = until
            elif peer.trigger_time >= self.horizon:
                self.advanced = self.horizon  # a step completing at T triggers nothing

    def _own_trigger(self) -> float | None:
        t = self.peer.trigger_time
        return t if t is not None and t < self.horizon else None

    def _true_of_me(self, report: Reached) -> bool:
        """Whether a report about this peer (not made by it: a forgery, or a report of
        the process it replaced) is true of its own steps."""
        self._advance(min(report.time, self.horizon))
        trigger = self._own_trigger()
        if report.trigger is not None:
            return report.trigger == trigger
        return report.time < trigger if trigger is not None else report.time <= self.advanced

    def waiting_for(self) -> list[int]:
        """The peers whose reports (or, once paused, counts) this peer still lacks."""
        if self.tau is None:
            first = self.round.candidate()
            return [o for o in range(self.agents)
                    if self.round.trigger[o] is None and self.round.bound[o] < first]
        return [o for o in range(self.agents) if o not in self.accepted]

    def _report(self, report: Reached) -> None:
        """Record this peer's own report (in ticks) and flood it (in simulated time)."""
        self.round.record(report)
        if report.trigger is None:
            self.reported = report.time
        wire = self._sent(report)
        self.peer.outbox.extend((v, wire) for v in self.peer.neighbors)
        self._decide()

    def _sent(self, report: Reached) -> Reached:
        """A report in ticks as it travels: in simulated time."""
        time = self.grid.time
        trigger = None if report.trigger is None else time(report.trigger)
        return Reached(report.epoch, report.agent, time(report.time), trigger)

    def _received(self, report: Reached) -> Reached:
        """A received report in ticks; :class:`Invalid` (422) if a time is off the grid."""
        trigger = None if report.trigger is None else self._tick(report.trigger, "trigger")
        return Reached(report.epoch, report.agent, self._tick(report.time, "reached time"),
                       trigger)

    def _tick(self, t: float, what: str) -> float:
        """The tick of a received time; :class:`Invalid` (422) if the run has none."""
        horizon = self.plan.horizon
        if not (math.isfinite(t) and 0.0 <= t <= horizon):
            raise Invalid(422, f"{what} {t} is outside [0, {horizon}]")
        try:
            return self.grid.ticks(t)
        except ValueError as exc:
            raise Invalid(422, f"{what} {t}: {exc}") from None

    # -- messages from neighbours ----------------------------------------------------------
    def accept(self, sender: int, message: GossipMessage) -> bool:
        """Check ``message`` from neighbour ``sender`` and apply it; False if it is a
        duplicate (no effect). Raises :class:`Invalid` and changes nothing on refusal."""
        if not 0 <= message.agent < self.agents:
            raise Invalid(422, f"agent {message.agent} is outside 0..{self.agents - 1}")
        epoch = message.epoch
        if epoch < 0:
            raise Invalid(422, f"epoch must be >= 0, got {epoch}")
        if epoch < self.epoch:
            return False  # a late copy of a finished epoch
        if epoch > self.epoch + 1:
            raise Invalid(409, f"epoch {epoch} traffic cannot exist while peer "
                               f"{self.peer.index} is in epoch {self.epoch}")
        if epoch == self.epoch + 1 and not (isinstance(message, Reached)
                                            and self.following is not None):
            raise Invalid(425, f"epoch {epoch} traffic before peer {self.peer.index} has "
                               f"finished epoch {self.epoch}: send it again shortly")
        if isinstance(message, Reached):
            return self._accept_reached(sender, message, self._received(message))
        if self.tau is None:
            raise Invalid(425, f"peer {self.peer.index} has not fixed epoch {epoch}'s pause "
                               "yet: send this again shortly")
        if self.over:
            raise Invalid(409, f"epoch {epoch} ends the run at the horizon: it has no sync")
        if isinstance(message, msg.SyncRequest):
            return self._accept_request(sender, message)
        return self._accept_counts(sender, message)

    def _accept_reached(self, sender: int, wire: Reached, report: Reached) -> bool:
        """``wire`` as received, ``report`` the same in ticks."""
        rnd = self.round if report.epoch == self.epoch else self.following
        assert rnd is not None  # accept() takes next-epoch reports once tau* is fixed
        if report.agent == self.peer.index:
            try:
                new, consistent = rnd.check(report), True
            except Invalid:
                new, consistent = True, False
            if not consistent or (new and rnd is self.round and self.tau is None
                                  and not self._true_of_me(report)):
                raise Invalid(409, f"peer {self.peer.index} did not send {wire}: it is "
                                   "false of its steps")
            return False  # not false of this peer (which sends its own reports)
        if not rnd.check(report) or (rnd is self.round and self.tau is not None):
            return False  # nothing new, or the pause is fixed: it changes nothing
        rnd.record(report)
        self.peer.outbox.extend((v, wire) for v in self.peer.neighbors if v != sender)
        if rnd is self.round:
            self._decide()
        return True

    def _accept_request(self, sender: int, request: msg.SyncRequest) -> bool:
        o = request.agent
        if not (self.round.trigger[o] == self.tau == self._tick(request.time, "time")):
            raise Invalid(422, f"peer {o} has no kept trigger at {request.time} in epoch "
                               f"{self.epoch}: the epoch pauses at {self.grid.time(self.pause)}")
        if o in self.requests:
            return False
        self.requests.add(o)
        self.peer.receive(sender, request, self.pause)
        return True

    def _accept_counts(self, sender: int, counts: msg.Counts) -> bool:
        o = counts.agent
        if o in self.accepted:
            if _same(self.accepted[o], counts):
                return False
            raise Invalid(409, f"conflicting counts of peer {o} for epoch {self.epoch}: "
                               "another copy with different content came first")
        self._check_counts(counts)
        self._record_counts(counts)
        self.peer.receive(sender, counts, self.pause)
        return True

    # -- checks ----------------------------------------------------------------------------
    def _check_counts(self, counts: msg.Counts) -> None:
        """Every field of peer ``o``'s epoch delta against what it could have done."""
        plan, peer, o = self.plan, self.peer, counts.agent
        check_counts(counts, plan.n_states, plan.n_actions)
        rows = {(s, a, s2) for s, a, s2, _ in counts.transitions}
        if len(rows) != len(counts.transitions):
            raise Invalid(422, "a transition [s, a, s_next] is listed twice")
        visits: dict[tuple[int, int], int] = {}
        for s, a, _, count in counts.transitions:
            if a != peer.policy[s]:
                raise Invalid(422, f"action {a} in state {s} is not epoch {self.epoch}'s "
                                   f"policy action {int(peer.policy[s])}")
            visits[(s, a)] = visits.get((s, a), 0) + count
        if len({tuple(p) for p in counts.pairs}) != len(counts.pairs) or len(
                counts.pairs) != len(visits):
            raise Invalid(422, "give each visited pair [s, a] exactly once in pairs")
        tau = self.pause
        steps, last = self._steps_by(o, tau)
        if counts.steps not in steps:
            raise Invalid(422, f"peer {o} completes {steps.start} steps in epoch "
                               f"{self.epoch} (by {self.grid.time(tau)}), not "
                               f"{counts.steps}")
        limits = self.limits
        at_limit = sum(count == limits[s, a] for (s, a), count in visits.items())
        over = [(s, a) for (s, a), count in visits.items() if count > limits[s, a]]
        requester = self.round.trigger[o] == tau
        if over or at_limit != int(requester):
            raise Invalid(422, f"peer {o}'s visits {over or sorted(visits)} do not fit the "
                               f"trigger rule: its epoch ends at its first trigger"
                               + (" (it requested this sync)" if requester else ""))
        if counts.steps and requester and not self._same_time(last(counts.steps), tau):
            raise Invalid(422, f"peer {o}'s trigger step does not complete at "
                               f"{self.grid.time(tau)}")
        balance = np.zeros(plan.n_states, dtype=np.int64)
        for s, _, s2, count in counts.transitions:
            balance[s] += count
            balance[s2] -= count
        start = self.state[o]
        balance[start] -= 1
        ends = np.flatnonzero(balance)
        if not (len(ends) == 0 or (len(ends) == 1 and balance[ends[0]] == -1)):
            raise Invalid(422, f"the transitions are no path of peer {o} from its state "
                               f"{start}")
        means = np.asarray(plan.rewards)
        for (s, a), r in zip(counts.pairs, counts.reward_sums, strict=True):
            n = visits[(s, a)]
            ok = (r == int(r) if not plan.deterministic_rewards
                  else math.isclose(r, n * means[s, a], rel_tol=1e-9, abs_tol=1e-12))
            if not ok:
                raise Invalid(422, f"reward sum {r} at {[s, a]} is no sum of {n} rewards")

    def _same_time(self, a: float, b: float) -> bool:
        """Ticks are exact; random float times are equal up to rounding."""
        return a == b if self.grid.exact else math.isclose(a, b, rel_tol=1e-12,
                                                           abs_tol=1e-12)

    def _steps_by(self, o: int, until: float):
        """The step counts peer ``o`` may have completed in the epoch by tick ``until``
        (exactly one on an exact grid; random times: a float-rounding margin either side),
        and the completion tick of a count."""
        plan, grid = self.plan, self.grid
        speed = plan.speeds[o]
        args = (plan.duration_kind, grid.step(speed), speed, plan.sigma, plan.seed, o,
                self.steps[o], self.clock[o])
        margin = 0.0 if grid.exact else 1e-9 * max(1.0, abs(until))
        low, _ = _completions(*args, until - margin)
        high, _ = _completions(*args, until + margin)

        def last(count: int) -> float:
            return float(_clock_after(*args, count))

        return range(low - self.steps[o], high - self.steps[o] + 1), last

    def _record_counts(self, counts: msg.Counts) -> None:
        o = counts.agent
        _, last = self._steps_by(o, self.pause)
        self.clock[o] = last(counts.steps) if counts.steps else self.clock[o]
        self.steps[o] += counts.steps
        balance = np.zeros(self.plan.n_states, dtype=np.int64)
        for s, _, s2, count in counts.transitions:
            balance[s] += count
            balance[s2] -= count
        balance[self.state[o]] -= 1
        ends = np.flatnonzero(balance)
        self.state[o] = int(ends[0]) if len(ends) else self.state[o]
        self.accepted[o] = counts

    # -- the epoch -------------------------------------------------------------------------
    def _decide(self) -> None:
        if self.tau is not None:
            return
        tau = self.round.decision()
        if tau is None:
            return
        self.tau = tau
        peer = self.peer
        if tau >= self.horizon:  # nobody triggered before the horizon: the run is over
            self.over = True
            peer.advance(self.horizon)
            if (peer.cut(self.horizon) and peer.trigger_time is not None
                    and peer.trigger_time < self.horizon):
                peer.sync_request()  # (cannot happen: a trigger before T fixes a pause)
            return
        # the fewest visits of a pair that trigger: visits * scale >= max(1, N_k) * share
        base = np.maximum(1, peer.epoch_start) * peer.trigger_share
        self.limits = np.maximum(1, -(-base // peer.trigger_scale))
        self.following = Round(self.epoch + 1, tau, self.agents, self.horizon, self.grid)
        peer.emit_trigger(tau)  # the pause: cut at tau*, flood the counts (and request)
        own = peer.deltas[peer.index]
        if self.round.trigger[peer.index] == tau:
            self.requests.add(peer.index)
        try:
            self._check_counts(own)
        except Invalid as exc:  # this peer's own delta: a bug, not a neighbour's fault
            raise RuntimeError(f"peer {peer.index}'s own counts fail the checks: {exc}") from exc
        self._record_counts(own)

    def next_epoch(self) -> None:
        """Synchronise on the pooled counts and start the next epoch."""
        peer, tau, following = self.peer, self.pause, self.following
        if following is None:
            raise RuntimeError(f"peer {peer.index} has no reports of epoch {self.epoch + 1}")
        self.previous = self._synced_messages()
        peer.synchronize()
        peer._new_epoch(peer.epoch)
        self.sync_times.append(tau)
        self.epoch += 1
        self.round, self.following = following, None
        self.advanced = tau
        self.reported = -math.inf
        self.tau = None
        self.accepted = {}
        self.requests = set()
        self.visits.append(peer.epoch_start.copy())
        self._mark_start()

    # -- replacement ------------------------------------------------------------------------
    def snapshot(self) -> Snapshot:
        """What a replacement of any neighbour needs: the run's history up to this epoch's
        start and every message of this epoch (and the next) this peer has accepted."""
        transitions, reward_sums, total = self.pooled
        messages: list[GossipMessage] = []
        for rnd in (self.round, self.following):
            if rnd is None:
                continue
            for o in range(self.agents):
                trigger = rnd.trigger[o]
                if trigger is not None:
                    messages.append(self._sent(Reached(rnd.epoch, o, trigger, trigger)))
                elif rnd.bound[o] > -math.inf:
                    messages.append(self._sent(Reached(rnd.epoch, o, rnd.bound[o])))
        # the previous epoch's too: a neighbour may still be in it
        messages += [*self.previous, *self._synced_messages()]
        steps, clock, state = self.origins
        times = self.grid.times
        return Snapshot(self.epoch, times(self.sync_times).tolist(),
                        [p.tolist() for p in self.peer.policies[:self.epoch + 1]],
                        [v.tolist() for v in self.visits], transitions.tolist(),
                        reward_sums.tolist(), int(total), steps, times(clock).tolist(),
                        state, messages)

    def _synced_messages(self) -> list[GossipMessage]:
        """The epoch's requests and counts accepted here (as sent)."""
        time = self.grid.time
        return [*(msg.SyncRequest(self.epoch, o, time(self.pause)) for o in sorted(self.requests)),
                *(self.accepted[o] for o in sorted(self.accepted))]

    def restore(self, snapshot: Snapshot) -> None:
        """Become this peer as it was at the start of ``snapshot``'s epoch: its steps are
        re-drawn (the randomness is a pure function of the seed, the peer and the step)
        under the recorded policies up to each recorded pause, then the snapshot's
        messages are applied as if received."""
        peer, me = self.peer, self.peer.index
        epoch = snapshot.epoch
        if self.epoch != 0 or peer.index >= len(snapshot.steps):
            raise ValueError("restore a fresh peer of the same run")
        sync_times = self.grid.ticks_of(snapshot.sync_times).tolist()
        for k in range(epoch):
            peer.begin_epoch(k, snapshot.policies[k], snapshot.visits[k])
            peer.advance(sync_times[k])
            kept, _, _ = peer.cut_and_take(sync_times[k])
            if kept:
                peer.sync_request()
        if (int(peer.ints[STATE]) != snapshot.state[me]
                or int(peer.ints[STEP]) != snapshot.steps[me]):
            raise ValueError(f"the snapshot's history does not reproduce peer {me}: it "
                             f"ends in state {snapshot.state[me]} after "
                             f"{snapshot.steps[me]} steps, the replay after {peer.ints[STEP]}")
        stored = policy_dtype(peer.env.n_actions)
        peer.policies = [np.asarray(p, dtype=stored) for p in snapshot.policies]
        peer.counts.restore(np.asarray(snapshot.transitions, dtype=np.int64),
                            np.asarray(snapshot.reward_sums, dtype=np.float64), snapshot.total)
        peer.begin_epoch(epoch, peer.policies[epoch], snapshot.visits[epoch])
        peer._new_epoch(epoch)
        start = sync_times[-1] if epoch else 0.0
        self.epoch, self.sync_times = epoch, sync_times
        self.steps = list(snapshot.steps)
        self.clock = self.grid.ticks_of(snapshot.clock).tolist()
        self.state = list(snapshot.state)
        self.visits = [np.asarray(v, dtype=np.int64) for v in snapshot.visits]
        self.round = Round(epoch, start, self.agents, self.horizon, self.grid)
        self.advanced = start
        self._mark_start()

    def absorb(self, sender: int, snapshot: Snapshot) -> None:
        """Apply a neighbour's snapshot messages that are new here (the rest: ignored)."""
        for message in snapshot.messages:
            if message.agent != self.peer.index:
                # too early or already past here: a later snapshot brings what is missing
                with contextlib.suppress(Invalid):
                    self.accept(sender, message)


def _same(a: msg.Counts, b: msg.Counts) -> bool:
    return msg.encode(a) == msg.encode(b)
