"""A run's plan: everything needed to build its agents and coordinator, as plain data.

The in-process runtime builds every actor from one plan; over HTTP the coordinator sends
the plan to each agent process when it joins (it is JSON), so a remote agent is built
exactly as an in-process one.
"""

from __future__ import annotations

import msgspec
import numpy as np

from actorrl.config import RunConfig
from actorrl.durations import exact_shares
from actorrl.kernels.step import CONSTANT
from actorrl.learn import registry
from actorrl.result import SimulationResult, checkpoint_times, policy_dtype
from actorrl.runtime import messages as msg
from actorrl.runtime.agent import AgentActor, Environment
from actorrl.runtime.clock import TimeGrid
from actorrl.runtime.coordinator import Coordinator, SyncLog
from actorrl.runtime.runahead import WINDOWS, StopHint, Windows
from actorrl.runtime.transport.base import Accounting, Transport


def nested_laws(transitions: np.ndarray) -> list[list[list[float]]]:
    """``transitions.tolist()`` (equal to it) with every zero the same ``0.0`` object: a
    sparse MDP's laws cost a pointer per zero, not a float object (Taxi: 8 MB, not 30)."""
    n_states, n_actions, _ = transitions.shape
    laws = [[[0.0] * n_states for _ in range(n_actions)] for _ in range(n_states)]
    s, a, s_next = np.nonzero(transitions)
    for i, j, k, value in zip(s.tolist(), a.tolist(), s_next.tolist(),
                              transitions[s, a, s_next].tolist(), strict=True):
        laws[i][j][k] = value
    return laws


class RunPlan(msgspec.Struct, frozen=True, kw_only=True):
    """One run of dist-UCRL, mod-UCRL2, UCRL2 or the periodic baseline on the runtime."""

    algorithm: str
    agents: int
    horizon: float
    seed: int
    transitions: list[list[list[float]]]
    rewards: list[list[float]]
    initial: list[float]
    deterministic_rewards: bool
    gain: float
    duration_kind: int
    speeds: list[float]
    sigma: float
    speed_aware: bool
    latency: float
    period: int
    checkpoints: list[float]
    max_evi_iterations: int
    learner: str = "paper"
    learner_params: dict[str, float] = msgspec.field(default_factory=dict)

    @classmethod
    def build(cls, mdp, config: RunConfig, gain: float) -> RunPlan:
        """The plan of a central actors run of the validated ``config`` on ``mdp`` (whose
        optimal gain is ``gain``); raises if its times have no exact grid
        (:class:`~actorrl.runtime.clock.GridOverflow`)."""
        plan = cls(
            algorithm=config.algorithm, agents=config.agents, horizon=config.horizon,
            seed=config.seed, transitions=nested_laws(mdp.transitions),
            rewards=mdp.rewards.tolist(), initial=mdp.initial.tolist(),
            deterministic_rewards=mdp.deterministic_rewards, gain=float(gain),
            duration_kind=config.durations.kind_code,
            speeds=config.durations.speeds_for(config.agents).tolist(),
            sigma=config.durations.sigma, speed_aware=config.trigger == "speed-aware",
            latency=config.latency, period=config.period or 0,
            checkpoints=checkpoint_times(config.horizon, config.checkpoints).tolist(),
            max_evi_iterations=config.max_evi_iterations, learner=config.learner,
            learner_params=dict(config.learner_params),
        )
        plan.grid  # noqa: B018 -- checked before anything runs
        plan.trigger(0)
        return plan

    @property
    def grid(self) -> TimeGrid:
        """The run's tick grid: exact for constant durations, float time otherwise."""
        return TimeGrid.build(self.duration_kind == CONSTANT, self.speeds, self.horizon,
                              (self.latency, float(self.period)))

    @property
    def interleaved(self) -> bool:
        """mod-UCRL2: the server checks the trigger after every agent-step."""
        return self.algorithm == "mod-ucrl2"

    @property
    def n_states(self) -> int:
        return len(self.rewards)

    @property
    def n_actions(self) -> int:
        return len(self.rewards[0])


    def environment(self) -> Environment:
        return Environment.build(self.transitions, self.rewards, self.initial,
                                 self.deterministic_rewards, self.gain)

    def trigger(self, agent: int) -> tuple[int, int]:
        """``(scale, share)`` of agent ``agent``'s trigger, integers (scale 0: none): the
        paper's ``(M, 1)``, or the speed-aware ``(sum V, V_i)`` with ``V`` the speeds as
        exact integers in proportion (``v_i / sum(v) = V_i / sum V``)."""
        if self.algorithm in ("periodic", "mod-ucrl2"):
            return 0, 1
        if self.speed_aware:
            samples = max(2**40, 2 * sum(self.speeds) * self.horizon)  # a bound on N and nu
            shares = exact_shares(self.speeds, samples)
            return sum(shares), shares[agent]
        return self.agents, 1

    def checkpoint_ticks(self, grid: TimeGrid | None = None) -> np.ndarray:
        """The checkpoints on the run's grid (``grid``: the run's :attr:`grid`, if built
        already)."""
        return (grid or self.grid).ticks_of(self.checkpoints)

    def agent(self, index: int, env: Environment, transport: Transport, clock,
              grid: TimeGrid | None = None, hint: StopHint | None = None,
              checkpoints: np.ndarray | None = None) -> AgentActor:
        """Agent ``index``'s actor. Agents of one process can share what is built once:
        ``grid`` (the run's :attr:`grid`), ``hint`` (a :meth:`stop_hint`) and
        ``checkpoints`` (:meth:`checkpoint_ticks`)."""
        scale, share = self.trigger(index)
        grid = grid or self.grid
        if checkpoints is None:
            checkpoints = self.checkpoint_ticks(grid)
        return AgentActor(index, env, self.seed, self.duration_kind, self.speeds[index],
                          self.sigma, scale, share, checkpoints,
                          report_steps=self.interleaved, grid=grid,
                          fleet_trigger=not self.speed_aware, transport=transport, clock=clock,
                          hint=hint)

    def stop_hint(self) -> StopHint:
        """An early-stop hint for agents of this run that share one process."""
        return StopHint(self.grid.ticks(self.latency))

    def coordinator(self, transport: Transport, agent_timeout: float | None = None,
                    env: Environment | None = None,
                    windows: Windows = WINDOWS) -> Coordinator:
        """The run's coordinator (``env``: the run's :meth:`environment`, if built
        already: the coordinator pools counts by the entries of its step table;
        ``windows``: its run-ahead, :data:`~actorrl.runtime.runahead.HINTED_WINDOWS`
        for agents that share a :meth:`stop_hint`)."""
        env = env or self.environment()
        return Coordinator(
            self.n_states, self.n_actions, self.agents, self.horizon, transport,
            grid=self.grid, latency=self.latency,
            period=float(self.period) if self.algorithm == "periodic" else None,
            interleaved=self.interleaved, max_evi_iterations=self.max_evi_iterations,
            agent_timeout=agent_timeout, learner=registry.get(self.learner),
            learner_params=self.learner_params, seed=self.seed,
            step_table=(env.offsets, env.next_states), windows=windows,
        )

    def result(self, log: SyncLog, accounting: Accounting, server_triggers: list[int],
               engine: str = "actors") -> SimulationResult:
        # agents lost over HTTP never report: their rows are NaN (steps 0)
        by_agent = {r.agent: r for r in log.reports}
        empty = msg.Report(-1, 0, 0, 0, [float("nan")] * len(self.checkpoints),
                           [float("nan")] * len(self.checkpoints))
        reports = [by_agent.get(i, empty) for i in range(self.agents)]
        triggers = [r.triggers for r in reports]
        if self.interleaved:  # one modelled exchange per agent-step; the server triggers
            exchanges = sum(r.steps for r in reports)
            accounting.add_modelled("observation", exchanges)
            accounting.add_modelled("action", exchanges)
            triggers = server_triggers
        return SimulationResult(
            algorithm=self.algorithm, engine=engine, mode="central", agents=self.agents,
            horizon=self.horizon, seed=self.seed, n_states=self.n_states,
            n_actions=self.n_actions, optimal_gain=self.gain,
            checkpoints=np.array(self.checkpoints),
            regret=np.array([r.regret for r in reports]),
            pseudo_regret=np.array([r.pseudo_regret for r in reports]),
            sync_times=np.array(log.times), sync_samples=np.array(log.samples, dtype=np.int64),
            policies=np.array(log.policies, dtype=policy_dtype(self.n_actions)).reshape(
                -1, self.n_states),
            steps=np.array([r.steps for r in reports], dtype=np.int64),
            triggers=np.array(triggers, dtype=np.int64),
            evi_iterations=np.array(log.evi_iterations, dtype=np.int64),
            messages=dict(accounting.messages), bytes=dict(accounting.bytes),
            control_messages=dict(accounting.control_messages),
            wasted_steps=sum(r.wasted_steps for r in reports),
            trigger="speed-aware" if self.speed_aware else "paper",
            speeds=np.array(self.speeds),
            ticks_per_unit=self.grid.per_unit if self.grid.exact else 0,
            learner=self.learner, learner_params=dict(self.learner_params),
            details={"lost": log.lost} if log.lost else {},
        )
