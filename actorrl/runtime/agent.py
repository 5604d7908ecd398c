"""The agent: its environment copy, counters and speed, and the actor that serves it.

:class:`AgentCore` steps in compiled chunks (no per-step Python), tentatively, and keeps
exactly the steps a cut allows; the rest are discarded and re-drawn identically later.
:class:`AgentActor` is the asyncio task that drives a core from a coordinator's
messages, over any transport; gossip peers drive the same core themselves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from actorrl.kernels import chunk, core
from actorrl.kernels.step import initial_state, sampling_table, step_table
from actorrl.runtime import messages as msg
from actorrl.runtime.clock import TimeGrid, VirtualClock, WallClock
from actorrl.runtime.runahead import StopHint
from actorrl.runtime.transport.base import Transport

INITIAL_MARKS = 1 << 10
"""The undo buffer's first size, in marks (it doubles when a window needs more)."""


@dataclass(frozen=True)
class Environment:
    """The compiled tables of an MDP shared read-only by every agent of a run (its
    transitions as a :func:`~actorrl.kernels.step.step_table`)."""

    offsets: np.ndarray
    next_states: np.ndarray
    cdf: np.ndarray
    mean_rewards: np.ndarray
    bernoulli: bool
    initial_cdf: np.ndarray
    gain: float

    @classmethod
    def build(cls, transitions, rewards, initial, deterministic_rewards: bool,
              gain: float) -> Environment:
        """The tables of an MDP given by its arrays (or nested lists)."""
        return cls(*step_table(np.asarray(transitions, dtype=np.float64)),
                   np.ascontiguousarray(rewards, dtype=np.float64), not deterministic_rewards,
                   sampling_table(np.asarray(initial, dtype=np.float64)), gain)

    @property
    def n_states(self) -> int:
        return self.mean_rewards.shape[0]

    @property
    def n_actions(self) -> int:
        return self.mean_rewards.shape[1]


def _carve(dtype, **shapes: tuple[int, ...]) -> dict[str, np.ndarray]:
    """Zeroed C-contiguous arrays of these shapes, views of one block of ``dtype``."""
    sizes = [math.prod(shape) for shape in shapes.values()]
    block = np.zeros(sum(sizes), dtype=dtype)
    views, start = {}, 0
    for (name, shape), size in zip(shapes.items(), sizes, strict=True):
        views[name] = block[start:start + size].reshape(shape)
        start += size
    return views


class AgentCore:
    """Agent ``index``'s stepping, cut-back, counts and regret records.

    Its times (``advance``, ``cut``, ``trigger_time``) and ``checkpoints`` are ticks of
    the run's ``grid`` (``checkpoints`` is only read: a fleet can share one array); the
    times of its messages are simulated times.
    """

    # A fleet of thousands takes turns: slots keep each agent's attributes in a few
    # cache lines (measured: M = 1,024 runs about 4% faster than with a __dict__).
    __slots__ = (
        "_advance", "_begin", "_cut", "_cut_and_take", "checkpoints", "delta_rewards",
        "delta_transitions", "env", "epoch", "epoch_start", "epoch_visits", "fleet_trigger",
        "floats", "grid", "index", "ints", "mark_states", "mark_times", "policy",
        "progress_log", "pseudo_regret", "regret", "report_steps", "seed", "stride",
        "tables", "touched", "trigger", "trigger_time", "triggers", "visited",
        "wasted_steps")

    def __init__(
        self,
        index: int,
        env: Environment,
        seed: int,
        duration_kind: int,
        speed: float,
        sigma: float,
        trigger_scale: int,
        trigger_share: int,
        checkpoints: np.ndarray,
        buffer_size: int | None = None,
        report_steps: bool = False,
        *,
        grid: TimeGrid,
        fleet_trigger: bool = True,
    ) -> None:
        self.index = index
        self.seed = seed
        self.env = env
        self.grid = grid
        s, a = env.n_states, env.n_actions
        entries = env.next_states.shape[0]
        # The tables the kernels update, in two blocks (one allocation each: an agent's
        # round touches few cache lines, which matters in fleets of thousands).
        ints = _carve(np.int64, ints=(chunk.N_INTS,), trigger=(2,), epoch_visits=(s, a),
                      visited=(s * a + 1,), delta_transitions=(entries,),
                      touched=(2 * entries + 1,))
        floats = _carve(np.float64, floats=(chunk.N_FLOATS,), progress_log=(4,),
                        delta_rewards=(s, a), regret=(len(checkpoints),),
                        pseudo_regret=(len(checkpoints),))
        self.trigger = ints["trigger"]
        self.trigger[:] = trigger_scale, trigger_share
        # the paper's rule, whose scale is the fleet's size
        self.fleet_trigger = fleet_trigger and trigger_share == 1 and trigger_scale > 0
        self.report_steps = report_steps  # mod-UCRL2: the server checks every step
        self.checkpoints = checkpoints
        first = initial_state(env.initial_cdf, seed, index)
        self.ints = ints["ints"]
        self.ints[:] = first, 0, index, seed, duration_kind, 0
        self.floats = floats["floats"]
        self.floats[:] = 0.0, speed, sigma, 0.0, grid.step(speed)
        # the undo buffer's marks (mod-UCRL2's server reads every step: a mark each)
        self.stride = 1 if report_steps else chunk.STRIDE
        self.mark_states = np.empty(buffer_size or INITIAL_MARKS, dtype=np.int64)
        self.mark_times = np.empty(buffer_size or INITIAL_MARKS)
        self.policy = np.zeros(s, dtype=np.int64)
        self.epoch_start = np.zeros((s, a), dtype=np.int64)
        self.epoch_visits = ints["epoch_visits"]
        self.visited = ints["visited"]  # the pairs epoch_visits counts
        self.epoch = 0
        # the samples not uploaded yet (tentative ones included until a cut), counted by
        # step-table entry: memory for the MDP's non-zeros, not S x A x S
        self.delta_transitions = ints["delta_transitions"]
        self.touched = ints["touched"]  # uploads in O(touched): chunk.new_touched
        self.delta_rewards = floats["delta_rewards"]
        self.progress_log = floats["progress_log"]
        self.regret = floats["regret"]
        self.pseudo_regret = floats["pseudo_regret"]
        self.trigger_time: float | None = None
        self.triggers = 0
        self.wasted_steps = 0
        self._bind()

    def _bind(self) -> None:
        """Put the agent's tables in one compiled struct and take the kernels' compiled
        entries for it (again after a table is replaced)."""
        env = self.env
        self.tables = core.tables(
            offsets=env.offsets, next_states=env.next_states, cdf=env.cdf,
            mean_rewards=env.mean_rewards, bernoulli=env.bernoulli, gain=env.gain,
            policy=self.policy, epoch_start=self.epoch_start, epoch_visits=self.epoch_visits,
            visited=self.visited,
            trigger=self.trigger, ints=self.ints, floats=self.floats,
            stride=self.stride, mark_states=self.mark_states, mark_times=self.mark_times,
            transitions=self.delta_transitions, reward_sums=self.delta_rewards,
            touched=self.touched, checkpoints=self.checkpoints, progress=self.progress_log,
            regret=self.regret, pseudo_regret=self.pseudo_regret)
        self._advance, self._cut, self._cut_and_take, self._begin = core.entries(
            self.tables)

    @property
    def trigger_scale(self) -> int:
        """The trigger's scale (``M`` for the paper's rule; 0: never triggers)."""
        return int(self.trigger[0])

    @trigger_scale.setter
    def trigger_scale(self, scale: int) -> None:
        self.trigger[0] = scale

    @property
    def trigger_share(self) -> int:
        """The trigger's share (1 for the paper's rule)."""
        return int(self.trigger[1])

    def begin_epoch(self, epoch: int, policy, visits, agents: int | None = None) -> None:
        """Start epoch ``epoch`` with its policy and ``N_k`` (arrays or nested lists; the
        arrays are kept, not copied, and must not change after); ``agents``, when
        given, is the fleet's new size for the paper's trigger."""
        policy = np.ascontiguousarray(policy, dtype=np.int64)
        visits = np.ascontiguousarray(visits, dtype=np.int64)
        if policy.shape != self.policy.shape or visits.shape != self.epoch_start.shape:
            raise ValueError(
                f"agent {self.index}: a policy of shape {policy.shape} and visits of shape "
                f"{visits.shape} do not fit an MDP of {self.epoch_start.shape} pairs")
        if agents is not None and self.fleet_trigger:
            self.trigger[0] = agents
        self.epoch = epoch
        self._begin(self.tables, policy, visits)
        self.policy, self.epoch_start = policy, visits  # the struct's, read only
        self.trigger_time = None

    def advance(self, until: float, final: float = 0.0) -> None:
        """Take tentative steps completing by ``until`` (or up to this epoch's trigger).

        Steps completed by ``final`` (no cut of the epoch can come before it: the end of
        the coordinator's previous window) leave the undo buffer first.
        """
        if self.trigger_time is not None:
            return
        while True:
            status = self._advance(self.tables, until, final)
            if status == chunk.TRIGGERED:
                self.trigger_time = float(self.floats[chunk.TIME])
                return
            if status == chunk.REACHED:
                return
            self.mark_states = np.concatenate([self.mark_states, self.mark_states])
            self.mark_times = np.concatenate([self.mark_times, self.mark_times])
            self._bind()
            # The buffer grew: go on with every step of this window still buffered (they
            # are the window's tentative steps, which mod-UCRL2's server reads).
            final = -math.inf

    def cut(self, until: float) -> bool:
        """Keep the tentative steps completed by ``until``; True if the trigger is kept."""
        buffered = int(self.ints[chunk.BUFFERED])
        return self._kept(buffered, self._cut(self.tables, until))

    def cut_and_take(self, until: float) -> tuple[bool, msg.Counts, int | None]:
        """:meth:`cut`, then the samples not uploaded yet as a message (they are cleared),
        in one compiled call; also the message's encoded size, counted by that call (None
        where it could not be: reward sums that are not integers)."""
        buffered, keep, rows, pairs, sums, steps, chars = self._cut_and_take(self.tables,
                                                                             until)
        counts = msg.Counts(self.epoch, self.index, steps, rows, pairs, sums)
        return self._kept(buffered, keep), counts, msg.counts_size(counts, chars)

    def _kept(self, buffered: int, keep: int) -> bool:
        self.wasted_steps += buffered - keep
        kept_trigger = self.trigger_time is not None and keep == buffered
        if not kept_trigger:
            self.trigger_time = None
        return kept_trigger

    @property
    def time(self) -> float:
        """The completion tick of the last step taken."""
        return float(self.floats[chunk.TIME])

    def progress(self) -> msg.Progress:
        grid = self.grid
        time = grid.time(self.time)
        if not self.report_steps:
            trigger = None if self.trigger_time is None else grid.time(self.trigger_time)
            return msg.Progress(self.epoch, self.index, time, trigger)
        n = int(self.ints[chunk.BUFFERED])  # a mark per step: its start state and time
        states = self.mark_states[:n]
        pairs = np.column_stack([states, self.policy[states]])
        completions = np.append(self.mark_times[1:n], self.time) if n else self.mark_times[:0]
        return msg.Progress(self.epoch, self.index, time, None, grid.times(completions), pairs)

    def sync_request(self) -> msg.SyncRequest:
        """The request of this epoch's kept trigger (counted as sent)."""
        if self.trigger_time is None:
            raise RuntimeError(f"agent {self.index} has no kept trigger to request a sync for")
        self.triggers += 1
        return msg.SyncRequest(self.epoch, self.index, self.grid.time(self.trigger_time))

    def finish(self) -> msg.Report:
        """Record the remaining checkpoints (end of the run) and report."""
        chunk.finish_checkpoints(self.env.gain, self.checkpoints, self.progress_log,
                                 self.regret, self.pseudo_regret)
        return self.report()

    @property
    def simulated_time(self) -> float:
        """The completion time of the agent's last step taken (in simulated time)."""
        return self.grid.time(self.time)

    def checkpoint(self) -> msg.AgentState:
        """The agent's position after its last upload (no tentative steps pending)."""
        return msg.AgentState(self.epoch, self.ints.tolist(), self.floats.tolist(),
                              self.progress_log.tolist(), self.regret.tolist(),
                              self.pseudo_regret.tolist(), self.triggers, self.wasted_steps)

    def restore(self, state: msg.AgentState) -> None:
        """Continue from a :meth:`checkpoint` of this agent (taken by another process)."""
        if len(state.ints) != len(self.ints) or len(state.floats) != len(self.floats) \
                or len(state.regret) != len(self.regret):
            raise ValueError("the saved agent state does not fit this run")
        self.epoch = state.epoch
        self.ints[:] = state.ints
        self.floats[:] = state.floats
        self.progress_log[:] = state.progress
        self.regret[:] = state.regret
        self.pseudo_regret[:] = state.pseudo_regret
        self.triggers = state.triggers
        self.wasted_steps = state.wasted_steps

    def report(self) -> msg.Report:
        return msg.Report(
            self.index, int(self.ints[chunk.STEP]), self.triggers, self.wasted_steps,
            self.regret.tolist(), self.pseudo_regret.tolist(),
        )


class AgentActor(AgentCore):
    """Agent ``index`` of a run as an asyncio actor, reacting to the coordinator's messages
    (``hint``: the early-stop hint it shares with the agents of its process, if any)."""

    __slots__ = ("answered", "clock", "hint", "policies_seen", "transport")

    def __init__(self, *args, transport: Transport, clock: VirtualClock | WallClock,
                 hint: StopHint | None = None, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.transport = transport
        self.clock = clock
        self.hint = hint
        self.policies_seen = False
        # the last pause's epoch and replies (with their sizes when known)
        self.answered: tuple[int, list[tuple[msg.SyncRequest | msg.Counts, int | None]]] = (
            -1, [])

    async def run(self) -> None:
        """Serve messages until :class:`~actorrl.runtime.messages.Finish`."""
        receive = self.transport.agent_receiver(self.index)
        send = self.transport.to_coordinator
        post = self.transport.agent_poster()  # sends that need no await, if any
        realtime = self.clock.realtime
        ticks = self.grid.ticks  # messages carry times on the grid: exact ticks back
        hint = self.hint
        while True:
            message = await receive()
            if type(message) is msg.Advance:
                until = ticks(message.until)
                if message.upload:
                    self.advance(until, ticks(message.final))
                    if realtime:
                        await self.clock.wait_until(message.until)
                    _, counts, size = self.cut_and_take(until)
                    await send(counts, size)
                    continue
                if hint is None:
                    self.advance(until, ticks(message.final))
                else:  # no step after a trigger already found can be kept
                    self.advance(min(until, hint.get(message.epoch)), ticks(message.final))
                    if self.trigger_time is not None:
                        hint.offer(message.epoch, self.trigger_time)
                if realtime:
                    await self.clock.wait_until(message.until)
                if post is None:
                    await send(self.progress())
                else:
                    post(self.progress())
            elif type(message) is msg.Pause:
                if message.epoch != self.answered[0]:
                    kept, counts, size = self.cut_and_take(ticks(message.until))
                    self.answered = (message.epoch, [(self.sync_request(), None), (counts, size)]
                                     if kept else [(counts, size)])
                for reply, size in self.answered[1]:  # a pause sent again: the same answer
                    if post is None:
                        await send(reply, size)
                    else:
                        post(reply, size)
            elif type(message) is msg.Policy:
                if message.epoch > self.epoch or not self.policies_seen:
                    self.policies_seen = True  # a re-sent policy (reconnection) is ignored
                    self.begin_epoch(message.epoch, message.policy, message.visits,
                                     message.agents)
            elif type(message) is msg.Finish:
                # A request sent before the horizon counts even if no sync can follow it.
                if (self.cut(ticks(message.until)) and self.trigger_time is not None
                        and self.trigger_time < ticks(message.horizon)):
                    await send(self.sync_request())
                await send(self.finish())
                return
            else:
                raise TypeError(
                    f"agent {self.index} cannot handle {type(message).__name__}")
