"""The agent actor: one asyncio task that owns its environment copy, counters and speed.

It steps in compiled chunks (no per-step Python), tentatively, and keeps exactly the
steps the coordinator's cut allows; the rest are discarded and re-drawn identically
later. Its loop only reacts to messages, so any transport can carry them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from actorrl.kernels import chunk
from actorrl.kernels.step import initial_state
from actorrl.runtime import messages as msg
from actorrl.runtime.clock import VirtualClock, WallClock
from actorrl.runtime.transport.base import Transport


@dataclass(frozen=True)
class Environment:
    """The compiled tables of an MDP shared read-only by every agent of a run."""

    cdf: np.ndarray
    mean_rewards: np.ndarray
    bernoulli: bool
    initial_cdf: np.ndarray
    gain: float

    @property
    def n_states(self) -> int:
        return self.mean_rewards.shape[0]

    @property
    def n_actions(self) -> int:
        return self.mean_rewards.shape[1]


class AgentActor:
    """Agent ``index`` of a run, reacting to the coordinator's messages."""

    def __init__(
        self,
        index: int,
        env: Environment,
        seed: int,
        duration_kind: int,
        speed: float,
        sigma: float,
        trigger_scale: float,
        trigger_share: float,
        checkpoints: np.ndarray,
        transport: Transport,
        clock: VirtualClock | WallClock,
        buffer_size: int = 1 << 14,
        report_steps: bool = False,
    ) -> None:
        self.index = index
        self.env = env
        self.transport = transport
        self.clock = clock
        self.trigger_scale = trigger_scale
        self.report_steps = report_steps  # mod-UCRL2: the server checks every step
        self.trigger_share = trigger_share
        self.checkpoints = checkpoints
        s, a = env.n_states, env.n_actions
        first = initial_state(env.initial_cdf, seed, index)
        # committed position, and the tentative one the kernel advances
        self.committed_ints = np.array([first, 0, index, seed, duration_kind, 0], dtype=np.int64)
        self.committed_floats = np.array([0.0, speed, sigma])
        self.ints = self.committed_ints.copy()
        self.floats = self.committed_floats.copy()
        self.steps_buffer = np.empty((buffer_size, 3), dtype=np.int64)
        self.values_buffer = np.empty((buffer_size, 2))
        self.policy = np.zeros(s, dtype=np.int64)
        self.epoch_start = np.zeros((s, a), dtype=np.int64)
        self.epoch_visits = np.zeros((s, a), dtype=np.int64)
        self.epoch = 0
        self.delta_transitions = np.zeros((s, a, s), dtype=np.int64)
        self.delta_rewards = np.zeros((s, a))
        self.delta_steps = 0
        self.progress = np.zeros(4)
        self.regret = np.zeros(len(checkpoints))
        self.pseudo_regret = np.zeros(len(checkpoints))
        self.trigger_time: float | None = None
        self.triggers = 0
        self.wasted_steps = 0

    async def run(self) -> None:
        """Serve messages until :class:`~actorrl.runtime.messages.Finish`."""
        while True:
            message = await self.transport.agent_inbox(self.index)
            if isinstance(message, msg.Policy):
                self._begin_epoch(message)
            elif isinstance(message, msg.Advance):
                self.advance(message.until)
                await self.clock.wait_until(message.until)
                if message.upload:
                    self.cut(message.until)
                    await self._upload()
                else:
                    await self.transport.to_coordinator(self._progress())
            elif isinstance(message, msg.Pause):
                if self.cut(message.until):
                    await self._request(message.until)
                await self._upload()
            elif isinstance(message, msg.Finish):
                # A request sent before the horizon counts even if no sync can follow it.
                if self.cut(message.until) and self.trigger_time < message.horizon:
                    await self._request(message.until)
                chunk.finish_checkpoints(self.env.gain, self.checkpoints, self.progress,
                                         self.regret, self.pseudo_regret)
                await self.transport.to_coordinator(self.report())
                return
            else:
                raise TypeError(f"agent {self.index} cannot handle {type(message).__name__}")

    def _progress(self) -> msg.Progress:
        time = float(self.floats[chunk.TIME])
        if not self.report_steps:
            return msg.Progress(self.epoch, self.index, time, self.trigger_time)
        n = int(self.ints[chunk.BUFFERED])
        times = self.values_buffer[:n, 1].copy()
        pairs = self.steps_buffer[:n, :2].copy()
        return msg.Progress(self.epoch, self.index, time, None, times, pairs)

    def _begin_epoch(self, message: msg.Policy) -> None:
        self.epoch = message.epoch
        self.policy = np.asarray(message.policy, dtype=np.int64)
        self.epoch_start = np.asarray(message.visits, dtype=np.int64)
        self.epoch_visits[:] = 0
        self.trigger_time = None

    def advance(self, until: float) -> None:
        """Run tentative steps completing by ``until`` (or up to this epoch's trigger).

        A further window of the same epoch means that no cut can come before the end of
        the previous one, so the steps buffered so far are committed first.
        """
        if self.trigger_time is not None:
            return
        self._commit(np.inf)
        while True:
            status = chunk.run_chunk(
                self.env.cdf, self.env.mean_rewards, self.env.bernoulli, self.policy,
                self.epoch_start, self.epoch_visits, self.trigger_scale, self.trigger_share,
                self.ints, self.floats, until, self.steps_buffer, self.values_buffer,
            )
            if status == chunk.TRIGGERED:
                self.trigger_time = float(self.floats[chunk.TIME])
                return
            if status == chunk.REACHED:
                return
            self._grow_buffer()

    def cut(self, until: float) -> bool:
        """Keep the tentative steps completed by ``until``; True if the trigger is kept."""
        buffered = int(self.ints[chunk.BUFFERED])
        keep = self._commit(until)
        self.wasted_steps += buffered - keep
        kept_trigger = self.trigger_time is not None and keep == buffered
        if not kept_trigger:
            self.trigger_time = None
        return kept_trigger

    def _commit(self, until: float) -> int:
        """Commit the buffered steps completed by ``until``; returns how many."""
        if not self.ints[chunk.BUFFERED]:
            return 0
        keep = chunk.commit(
            self.steps_buffer, self.values_buffer, until, self.ints, self.floats,
            self.committed_ints, self.committed_floats, self.env.mean_rewards, self.env.gain,
            self.delta_transitions, self.delta_rewards, self.checkpoints, self.progress,
            self.regret, self.pseudo_regret,
        )
        self.delta_steps += keep
        return keep

    async def _request(self, until: float) -> None:
        self.triggers += 1
        await self.transport.to_coordinator(
            msg.SyncRequest(self.epoch, self.index, float(self.trigger_time))
        )

    async def _upload(self) -> None:
        rows, pairs, sums = chunk.take_sparse(self.delta_transitions, self.delta_rewards)
        counts = msg.Counts(self.epoch, self.index, self.delta_steps, rows, pairs, sums)
        self.delta_steps = 0
        await self.transport.to_coordinator(counts)

    def report(self) -> msg.Report:
        return msg.Report(
            self.index, int(self.committed_ints[chunk.STEP]), self.triggers, self.wasted_steps,
            self.regret.tolist(), self.pseudo_regret.tolist(),
        )

    def _grow_buffer(self) -> None:
        self.steps_buffer = np.concatenate([self.steps_buffer, np.empty_like(self.steps_buffer)])
        self.values_buffer = np.concatenate(
            [self.values_buffer, np.empty_like(self.values_buffer)]
        )
