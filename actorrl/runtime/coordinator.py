"""The coordinator actor: Algorithm 2 at a central node, and the exact pause.

Each epoch it broadcasts the policy, then lets the agents run tentative steps in windows
of simulated time until the earliest triggering step ``tau*`` is known (optimistic
run-ahead: :class:`~actorrl.runtime.runahead.Windows`, by default twice the last epoch's
length, doubling). Every agent then keeps its steps completed by ``tau* + L`` (``L`` = 0
for the instant pause; an agent that triggers itself before that stops at its own
trigger), uploads its counts, and the coordinator synchronises as soon as every agent has
paused, at the latest stop.
No epoch starts at or after the horizon.

Times are ticks of the run's :class:`~actorrl.runtime.clock.TimeGrid` (exact for constant
speeds); messages, the log and the persistence hooks carry them as simulated times.
"""

from __future__ import annotations

import asyncio
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TypeVar

import numpy as np

from actorrl.kernels.interleave import first_doubling_trigger
from actorrl.learn import registry
from actorrl.learn.pooled import PooledCounts, PooledSamples
from actorrl.learn.registry import Learner
from actorrl.result import policy_dtype
from actorrl.runtime import messages as msg
from actorrl.runtime.clock import TimeGrid
from actorrl.runtime.runahead import WINDOWS, Windows
from actorrl.runtime.transport.base import Transport

Reply = TypeVar("Reply", msg.SyncRequest, msg.Counts, msg.Progress, msg.Report)
"""A message an agent sends the coordinator (each names its ``agent``)."""


@dataclass
class SyncLog:
    """What the coordinator did: one entry per synchronisation."""

    times: list[float] = field(default_factory=list)
    samples: list[int] = field(default_factory=list)
    policies: list[np.ndarray] = field(default_factory=list)
    evi_iterations: list[int] = field(default_factory=list)
    reports: list[msg.Report] = field(default_factory=list)
    lost: list[dict] = field(default_factory=list)


def lost_so_far(state: dict) -> list[dict]:
    """Every agent declared lost in a coordinator's durable state: its snapshot's list,
    the losses stored since (``lost``) and the end's list (``end``) are the same growing
    list at different moments, so the longest is the latest."""
    end = state.get("end")
    return max(state["log"]["lost"], state.get("lost") or [], end["lost"] if end else [],
               key=len)


class Coordinator(PooledSamples):
    """Runs the synchronisations of dist-UCRL, the periodic baseline or (``interleaved``)
    mod-UCRL2's server for ``agents`` agents."""

    def __init__(
        self,
        n_states: int,
        n_actions: int,
        agents: int,
        horizon: float,
        transport: Transport,
        grid: TimeGrid,
        latency: float = 0.0,
        period: float | None = None,
        interleaved: bool = False,
        max_evi_iterations: int = 100_000,
        agent_timeout: float | None = None,
        learner: Learner | None = None,
        learner_params: dict[str, float] | None = None,
        seed: int = 0,
        step_table: tuple[np.ndarray, np.ndarray] | None = None,
        windows: Windows = WINDOWS,
    ) -> None:
        self.agents = agents
        self.everyone = list(range(agents))  # the live agents
        self.agent_timeout = agent_timeout
        # called after every sync (persistence hooks)
        self.on_sync: Callable[[Coordinator], None] | None = None
        # called with the epoch and the stops once an epoch's cut is decided
        self.on_cut: Callable[[int, dict[int, float]], None] | None = None
        # called with the epoch and the final stops before the Finish events go out
        self.on_finish: Callable[[int, dict[int, float]], None] | None = None
        # called with the list of lost agents each time agents are declared lost
        self.on_lose: Callable[[list[dict]], None] | None = None
        self.grid = grid
        self.horizon = horizon
        self.horizon_ticks = grid.ticks(horizon)  # the horizon T in ticks
        self.transport = transport
        self.latency = grid.ticks(latency)
        self.period = grid.ticks(period) if period else None
        self.interleaved = interleaved
        self.windows = windows
        # who triggered in the last epoch, earliest first: told of the policy first (in
        # one process agents run in the order they are woken, and an early trigger
        # shortens the others' run-ahead: see runahead.StopHint)
        self.first_triggers: list[int] = []
        self.server_triggers = [0] * agents
        self.max_evi_iterations = max_evi_iterations
        self.learner = learner or registry.get("paper")
        self.learner_params = self.learner.resolve(learner_params)
        self.seed = seed
        if step_table is None:
            raise TypeError("Coordinator needs the environment's step_table "
                            "(offsets, next_states): RunPlan.coordinator passes it")
        self.counts = PooledCounts(*step_table, n_states, n_actions)
        self.policy_dtype = policy_dtype(n_actions)
        self.log = SyncLog()
        self.epoch = 0

    async def run(self, resume: dict | None = None) -> SyncLog:
        """Drive the whole run; returns the log with every agent's final report.

        ``resume`` (a snapshot of a previous coordinator of the same run, its acknowledged
        uploads of the current epoch and that epoch's cut if decided, or the end of the run
        and the acknowledged reports if it had ended, and the agents declared lost since
        the snapshot) continues that run.
        """
        if resume is None:
            await self._synchronize(0.0)
            start, length = 0.0, self.grid.ticks(1.0)
        else:
            resumed = await self._resume(resume)
            if resumed is None:  # the run had ended: the reports are all in
                return self.log
            start, length = resumed
        while True:
            if self.period:
                stop_all = await self._scheduled_cut(start, self.period)
            elif self.interleaved:
                stop_all = await self._find_interleaved_cut(start, length)
            else:
                stop_all = await self._find_cut(start, length)
            if stop_all is None:
                break
            length = max(stop_all - start, self.grid.min_window)
            start = stop_all
            await self._synchronize(stop_all)
        return self.log

    async def _find_cut(self, start: float, length: float) -> float | None:
        """One dist-UCRL epoch from ``start``; returns its sync time, or None at the end."""
        T = self.horizon_ticks
        grid = self.grid
        triggers: dict[int, float] = {}
        window = max(self.windows.first * length, grid.min_window)
        until = min(T, start + window)
        active = list(self.everyone)
        final = start  # no cut comes before the end of a window that found no trigger
        while True:
            await self.transport.broadcast(
                active, msg.Advance(self.epoch, grid.time(until), final=grid.time(final)))
            for progress in await self._gather(active, msg.Progress):
                if progress.trigger is not None:
                    triggers[progress.agent] = grid.ticks(progress.trigger)
            if triggers:
                target = min(T, min(triggers.values()) + self.latency)
                if until >= target:  # every agent has run past the cut
                    break
                active = [i for i in self.everyone if i not in triggers]
                if not active:
                    break
                final, until = until, target
            elif until >= T:
                target = T
                break
            else:
                window *= self.windows.growth
                final, until = until, min(T, until + window)
                active = list(self.everyone)
        self.first_triggers = sorted(triggers, key=triggers.__getitem__)
        stops = dict.fromkeys(self.everyone, target)
        for i, trigger in triggers.items():  # an agent that triggered stops at its trigger
            if trigger < target and i in stops:
                stops[i] = trigger
        end = max(stops.values())  # every agent has paused: the sync happens now
        if not triggers or end >= T:
            await self._finish(stops if triggers else dict.fromkeys(self.everyone, T))
            return None
        if self.on_cut is not None:
            self.on_cut(self.epoch, {i: grid.time(stop) for i, stop in stops.items()})
        await self._pause(stops, self.everyone)
        await self._collect_counts()
        return end

    async def _pause(self, stops: dict[int, float], agents: list[int]) -> None:
        receivers: dict[float, list[int]] = defaultdict(list)  # a broadcast per stop, O(M)
        for i in agents:
            receivers[stops[i]].append(i)
        for stop in sorted(receivers):
            await self.transport.broadcast(receivers[stop],
                                           msg.Pause(self.epoch, self.grid.time(stop)))

    async def _resume(self, state: dict) -> tuple[float, float] | None:
        """Take over a previous coordinator's run from its durable state; None if the run
        had ended (its end is then completed here)."""
        log = state["log"]
        self.counts.restore(state["transitions"], state["reward_sums"], state["total"])
        self.epoch = state["epoch"]
        self.everyone = list(log["everyone"])
        self.log.times = list(log["times"])
        self.log.samples = list(log["samples"])
        self.log.policies = [np.array(p, dtype=self.policy_dtype) for p in log["policies"]]
        self.log.evi_iterations = list(log["evi_iterations"])
        self.log.lost = list(log["lost"])
        # mod-UCRL2's triggers so far (a snapshot of an older version has none: zeros)
        self.server_triggers = list(log.get("server_triggers", self.server_triggers))
        fleet = self._fleet()  # what the snapshot's policy was announced with
        end = state.get("end")
        # Agents declared lost after the snapshot (each loss is stored when declared) stay
        # lost.
        lost = lost_so_far(state)
        self.log.lost = list(lost)
        gone = {entry["agent"] for entry in lost}
        self.everyone = [i for i in self.everyone if i not in gone]
        if not self.everyone:
            raise RuntimeError("every agent was lost: the run cannot go on")
        grid = self.grid
        times = [grid.ticks(t) for t in self.log.times[-2:]]
        start = times[-1]
        length = (max(times[-1] - times[-2], grid.min_window) if len(times) > 1
                  else grid.ticks(1.0))
        if end is not None:
            # The run had ended: no window runs again. The agents whose report was
            # acknowledged may have exited; the others get the same Finish again.
            stops = end["stops"]
            self.everyone = [i for i in self.everyone if i in stops]
            await self._announce(self.log.times[-1], fleet)
            await self._end(stops, [r for r in state.get("reports", ())
                                    if r.agent in self.everyone])
            return None
        await self._announce(self.log.times[-1], fleet)
        cut = state.get("cut")
        if cut is None:
            return start, length
        stops = {i: grid.ticks(stop) for i, stop in cut.items()}
        # The cut was decided: the uploads acknowledged before the restart count, the others
        # are asked for again (not of the agents lost since), then this epoch's sync happens
        # as it would have, at the latest stop of the cut.
        uploaded = {counts.agent for counts in state["uploads"]}
        for counts in state["uploads"]:
            self._add(counts)
        missing = [i for i in self.everyone if i not in uploaded]
        await self._pause(stops, missing)
        for counts in await self._gather(missing, msg.Counts):
            self._add(counts)
        end = max(stops.values())
        await self._synchronize(end)
        return end, max(end - start, grid.min_window)

    async def _gather(self, agents: list[int], kind: type[Reply]) -> list[Reply]:
        """One message of ``kind`` from each of ``agents`` (others are handled on the way).

        With an ``agent_timeout`` (wall-clock seconds), agents silent for that long are
        declared lost: they leave the fleet and the run goes on without them.
        """
        waiting = set(agents).intersection(self.everyone)
        got: list[Reply] = []
        receive = self.transport.coordinator_receiver()
        poll = self.transport.coordinator_poller()  # what was delivered already: no wait
        timeout = self.agent_timeout
        while waiting:
            message = poll()
            if message is None:
                try:
                    if timeout is None:
                        message = await receive()
                    else:
                        message = await asyncio.wait_for(receive(), timeout)
                except TimeoutError:
                    self._lose(waiting)
                    break
            if type(message) is kind and message.agent in waiting:
                waiting.discard(message.agent)
                got.append(message)
            else:
                self._absorb(message)
        return got

    def _absorb(self, message: msg.Message) -> None:
        """A message that is not the one awaited (requests and counts ride along)."""
        if isinstance(message, msg.Counts):
            self._add(message)

    def _add(self, counts: msg.Counts) -> None:
        self.counts.add(*msg.count_arrays(counts), counts.steps)

    def _lose(self, agents: set[int]) -> None:
        for i in sorted(agents):
            self.everyone.remove(i)
            self.log.lost.append({"agent": i, "epoch": self.epoch})
        if self.on_lose is not None:
            self.on_lose(self.log.lost)
        if not self.everyone:
            raise RuntimeError("every agent was lost: the run cannot go on")

    async def _find_interleaved_cut(self, start: float, length: float) -> float | None:
        """One mod-UCRL2 epoch: the server checks after every agent-step, in order of
        (completion time, agent); returns the sync time, or None at the end of the run."""
        T = self.horizon_ticks
        grid = self.grid
        visits = np.zeros_like(self.reward_sums, dtype=np.int64)
        epoch_start = self.counts.visits.copy()
        window = max(WINDOWS.first * length, grid.min_window)  # its agents share no hint
        until = min(T, start + window)
        final = start
        while True:
            await self.transport.broadcast(
                self.everyone, msg.Advance(self.epoch, grid.time(until), final=grid.time(final)))
            reports = sorted(await self._gather(self.everyone, msg.Progress),
                             key=lambda p: p.agent)
            stamps = [np.asarray(p.times, dtype=np.float64) for p in reports]
            times = grid.ticks_of(np.concatenate(stamps))
            pairs = np.concatenate(
                [np.asarray(p.pairs, dtype=np.int64).reshape(-1, 2) for p in reports]
            )
            agents = np.repeat(self.everyone, [len(t) for t in stamps])
            order = np.lexsort((agents, times))
            k = first_doubling_trigger(pairs, order, visits, epoch_start, until >= T)
            if k >= 0:
                break
            if until >= T:
                await self._finish(dict.fromkeys(self.everyone, T))
                return None
            window *= WINDOWS.growth
            final, until = until, min(T, until + window)
        tau, origin = float(times[order[k]]), int(agents[order[k]])
        self.server_triggers[origin] += 1
        before = grid.before(tau)  # later agents keep steps before tau only
        await self.transport.broadcast(self.everyone[: origin + 1],
                                       msg.Pause(self.epoch, grid.time(tau)))
        await self.transport.broadcast(self.everyone[origin + 1 :],
                                       msg.Pause(self.epoch, grid.time(before)))
        await self._collect_counts()
        return tau

    async def _scheduled_cut(self, start: float, period: float) -> float | None:
        """One epoch of the periodic baseline: a sync at the next multiple of ``period``."""
        boundary = start + period
        if boundary >= self.horizon_ticks:
            await self.transport.broadcast(self.everyone, msg.Advance(self.epoch, self.horizon))
            await self._gather(self.everyone, msg.Progress)
            await self._finish(dict.fromkeys(self.everyone, self.horizon_ticks))
            return None
        await self.transport.broadcast(self.everyone,
                                       msg.Advance(self.epoch, self.grid.time(boundary), True))
        await self._collect_counts()
        return boundary

    async def _collect_counts(self) -> None:
        uploads = await self._gather(list(self.everyone), msg.Counts)
        if len(uploads) == 1:
            self._add(uploads[0])
        elif uploads:  # one compiled call for all: the same sums, added in the same order
            rows, pairs, sums = zip(*map(msg.count_arrays, uploads), strict=True)
            self.counts.add(np.concatenate(rows), np.concatenate(pairs), np.concatenate(sums),
                            sum(counts.steps for counts in uploads))

    async def _finish(self, stops: dict[int, float]) -> None:
        """End the run: every live agent keeps its steps by its stop (ticks) and reports."""
        times = {i: self.grid.time(stops[i]) for i in self.everyone}
        if self.on_finish is not None:
            self.on_finish(self.epoch, times)
        await self._end(times, [])

    async def _end(self, stops: dict[int, float], reports: list[msg.Report]) -> None:
        """Send Finish (stops in simulated time) to the live agents not in ``reports`` (the
        reports received already) and gather their reports."""
        reported = {r.agent for r in reports}
        missing = [i for i in self.everyone if i not in reported]
        for i in missing:
            await self.transport.to_agent(i, msg.Finish(stops[i], self.horizon))
        reports = [*reports, *await self._gather(missing, msg.Report)]
        self.log.reports = sorted(reports, key=lambda r: r.agent)

    async def _synchronize(self, ticks: float) -> None:
        self.epoch = len(self.log.times)
        policy, iterations = self.learner.run(
            self.transitions, self.reward_sums, len(self.everyone), self.total, self.seed,
            self.epoch, self.max_evi_iterations, self.learner_params, counts=self.counts,
        )
        time = self.grid.time(ticks)
        self.log.times.append(time)
        self.log.samples.append(self.total)
        self.log.policies.append(policy.astype(self.policy_dtype))  # compact: see result
        self.log.evi_iterations.append(iterations)
        if self.on_sync is not None:
            self.on_sync(self)
        await self._announce(time, self._fleet())

    def _fleet(self) -> int | None:
        """The fleet's size a policy announces (None while no agent was lost)."""
        return len(self.everyone) if self.log.lost else None

    async def _announce(self, time: float, fleet: int | None) -> None:
        # the policy as the agents hold it (int64): converted once, not by every agent
        announcement = msg.Policy(self.epoch, time, self.log.policies[-1].astype(np.int64),
                                  self.counts.visits.copy(), fleet)
        await self.transport.broadcast(self._announcement_order(), announcement)

    def _announcement_order(self) -> list[int]:
        """The live agents, those that triggered in the last epoch first."""
        if not self.first_triggers:
            return self.everyone
        live = set(self.everyone)
        first = [i for i in self.first_triggers if i in live]
        told = set(first)
        return first + [i for i in self.everyone if i not in told]

    def durable_log(self) -> dict:
        """The log as plain data, for a snapshot."""
        return {"times": self.log.times, "samples": self.log.samples,
                "policies": [p.tolist() for p in self.log.policies],
                "evi_iterations": [int(i) for i in self.log.evi_iterations],
                "lost": self.log.lost, "everyone": self.everyone,
                "server_triggers": [int(n) for n in self.server_triggers]}
