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
        self.trigger_share = trigger_share
        self.report_steps = report_steps  # mod-UCRL2: the server checks every step
        self.checkpoints = checkpoints
        s, a = env.n_states, env.n_actions
        first = initial_state(env.initial_cdf, seed, index)
        self.ints = np.array([first, 0, index, seed, duration_kind, 0], dtype=np.int64)
        self.floats = np.array([0.0, speed, sigma, 0.0])
        self.states_buffer = np.empty(buffer_size, dtype=np.int64)
        self.times_buffer = np.empty(buffer_size)
        self.policy = np.zeros(s, dtype=np.int64)
        self.epoch_start = np.zeros((s, a), dtype=np.int64)
        self.epoch_visits = np.zeros((s, a), dtype=np.int64)
        self.epoch = 0
        # the samples not uploaded yet (tentative ones included until a cut)
        self.delta_transitions = np.zeros((s, a, s), dtype=np.int64)
        self.delta_rewards = np.zeros((s, a))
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
            if isinstance(message, msg.Advance):
                self.advance(message.until)
                if self.clock.realtime:
                    await self.clock.wait_until(message.until)
                if message.upload:
                    self.cut(message.until)
                    await self._upload()
                else:
                    await self.transport.to_coordinator(self._progress())
            elif isinstance(message, msg.Pause):
                if self.cut(message.until):
                    await self._request()
                await self._upload()
            elif isinstance(message, msg.Policy):
                self._begin_epoch(message)
            elif isinstance(message, msg.Finish):
                # A request sent before the horizon counts even if no sync can follow it.
                if self.cut(message.until) and self.trigger_time < message.horizon:
                    await self._request()
                chunk.finish_checkpoints(self.env.gain, self.checkpoints, self.progress,
                                         self.regret, self.pseudo_regret)
                await self.transport.to_coordinator(self.report())
                return
            else:
                raise TypeError(f"agent {self.index} cannot handle {type(message).__name__}")

    def _begin_epoch(self, message: msg.Policy) -> None:
        self.epoch = message.epoch
        self.policy = np.asarray(message.policy, dtype=np.int64)
        self.epoch_start = np.asarray(message.visits, dtype=np.int64)
        self.epoch_visits[:] = 0
        self.trigger_time = None

    def advance(self, until: float) -> None:
        """Take tentative steps completing by ``until`` (or up to this epoch's trigger).

        A further window of the same epoch means that no cut can come before the end of
        the previous one, so the steps taken so far become final: the buffer is emptied.
        """
        if self.trigger_time is not None:
            return
        self.ints[chunk.BUFFERED] = 0
        self.floats[chunk.BUFFER_START] = self.floats[chunk.TIME]
        env = self.env
        while True:
            status = chunk.run_chunk(
                env.cdf, env.mean_rewards, env.bernoulli, self.policy, self.epoch_start,
                self.epoch_visits, self.trigger_scale, self.trigger_share, self.ints,
                self.floats, until, self.states_buffer, self.times_buffer,
                self.delta_transitions, self.delta_rewards, env.gain, self.checkpoints,
                self.progress, self.regret, self.pseudo_regret,
            )
            if status == chunk.TRIGGERED:
                self.trigger_time = float(self.floats[chunk.TIME])
                return
            if status == chunk.REACHED:
                return
            self.states_buffer = np.concatenate([self.states_buffer, self.states_buffer])
            self.times_buffer = np.concatenate([self.times_buffer, self.times_buffer])

    def cut(self, until: float) -> bool:
        """Keep the tentative steps completed by ``until``; True if the trigger is kept."""
        buffered = int(self.ints[chunk.BUFFERED])
        if buffered:
            env = self.env
            keep = chunk.cut_back(
                env.cdf, env.mean_rewards, env.bernoulli, self.policy, self.ints, self.floats,
                until, self.states_buffer, self.times_buffer, self.delta_transitions,
                self.delta_rewards, self.checkpoints, self.progress,
            )
            self.wasted_steps += buffered - keep
        else:
            keep = 0
        kept_trigger = self.trigger_time is not None and keep == buffered
        if not kept_trigger:
            self.trigger_time = None
        return kept_trigger

    def _progress(self) -> msg.Progress:
        time = float(self.floats[chunk.TIME])
        if not self.report_steps:
            return msg.Progress(self.epoch, self.index, time, self.trigger_time)
        n = int(self.ints[chunk.BUFFERED])
        states = self.states_buffer[:n]
        pairs = np.column_stack([states, self.policy[states]])
        return msg.Progress(self.epoch, self.index, time, None, self.times_buffer[:n].copy(),
                            pairs)

    async def _request(self) -> None:
        self.triggers += 1
        await self.transport.to_coordinator(
            msg.SyncRequest(self.epoch, self.index, float(self.trigger_time))
        )

    async def _upload(self) -> None:
        rows, pairs, sums, steps = chunk.take_sparse(self.delta_transitions, self.delta_rewards)
        await self.transport.to_coordinator(
            msg.Counts(self.epoch, self.index, steps, rows, pairs, sums)
        )

    def report(self) -> msg.Report:
        return msg.Report(
            self.index, int(self.ints[chunk.STEP]), self.triggers, self.wasted_steps,
            self.regret.tolist(), self.pseudo_regret.tolist(),
        )
