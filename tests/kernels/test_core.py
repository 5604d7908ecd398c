"""The agent's struct shares its arrays, and its kernels take the chunk kernels' steps."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from actorrl.envs import garnet, riverswim
from actorrl.kernels import chunk, core
from actorrl.runtime.agent import AgentCore, Environment
from actorrl.runtime.clock import TimeGrid
from actorrl.solve import optimal_gain


def _agent(mdp, seed: int, kind: int = 0, speed: float = 1.0) -> AgentCore:
    env = Environment.build(mdp.transitions, mdp.rewards, mdp.initial,
                            mdp.deterministic_rewards, optimal_gain(mdp))
    grid = TimeGrid(1) if kind == 0 else TimeGrid(1, exact=False)
    return AgentCore(1, env, seed, kind, speed, 0.5, 2, 1, np.array([3.0, 50.0, 400.0]),
                     buffer_size=8, grid=grid)


def _reference_advance(a: AgentCore, until: float, final: float) -> int:
    """The chunk kernel called with the agent's arrays, as the struct's kernel calls it."""
    env = a.env
    return chunk.run_chunk(
        env.offsets, env.next_states, env.cdf, env.mean_rewards, env.bernoulli, a.policy,
        a.epoch_start, a.epoch_visits, a.trigger_scale, a.trigger_share, a.ints, a.floats,
        until, final, a.states_buffer, a.times_buffer, a.delta_transitions,
        a.delta_rewards, a.touched, env.gain, a.checkpoints, a.progress_log, a.regret,
        a.pseudo_regret)


def _state(a: AgentCore) -> list[np.ndarray]:
    """Everything the kernels write (of the undo buffer, its filled part)."""
    n = int(a.ints[chunk.BUFFERED])
    return [a.ints.copy(), a.floats.copy(), a.delta_transitions.copy(),
            a.delta_rewards.copy(), a.touched.copy(), a.progress_log.copy(),
            a.regret.copy(), a.pseudo_regret.copy(), a.epoch_visits.copy(),
            a.states_buffer[:n].copy(), a.times_buffer[:n].copy()]


def test_the_struct_shares_its_arrays_both_ways():
    a = _agent(riverswim(6), seed=3)
    a.begin_epoch(0, np.ones(6, dtype=np.int64), np.zeros((6, 2), dtype=np.int64))
    assert (a.policy == 1).all()  # written by the compiled begin_epoch, read here
    a.trigger_scale = 5  # written here, read by the kernel
    a.advance(10.0)
    assert a.ints[chunk.STEP] > 0 and a.epoch_visits.sum() == a.ints[chunk.BUFFERED]


@settings(max_examples=40, deadline=None)
@given(mdp=st.sampled_from([riverswim(6), garnet(7, 3, 3, seed=4)]),
       seed=st.integers(0, 2**32 - 1), kind=st.sampled_from([0, 2]),
       stops=st.lists(st.floats(0.5, 40.0), min_size=1, max_size=6))
def test_the_struct_kernels_take_the_chunk_kernels_steps(mdp, seed, kind, stops):
    """Two copies of one agent, one driven through its struct's compiled entries, the
    other by the chunk kernels on its arrays, stay equal through windows, cuts,
    uploads and new epochs (the buffer of 8 steps grows on the way)."""
    ours, theirs = _agent(mdp, seed, kind), _agent(mdp, seed, kind)
    rng = np.random.default_rng(seed)
    now = 0.0
    for epoch, length in enumerate(stops):
        policy = rng.integers(0, mdp.n_actions, mdp.n_states)
        visits = rng.integers(0, 30, (mdp.n_states, mdp.n_actions))
        ours.begin_epoch(epoch, policy, visits)
        theirs.policy, theirs.epoch_start = policy, visits
        theirs.epoch_visits.fill(0)
        until = now + length
        ours.advance(until, now)
        while (status := _reference_advance(theirs, until, now)) == chunk.FULL:
            theirs.states_buffer = np.concatenate([theirs.states_buffer] * 2)
            theirs.times_buffer = np.concatenate([theirs.times_buffer] * 2)
        assert (status == chunk.TRIGGERED) == (ours.trigger_time is not None)
        cut = now + length / 2
        _, upload = ours.cut_and_take(cut)
        want = chunk.cut_and_take(
            theirs.env.offsets, theirs.env.next_states, theirs.env.cdf,
            theirs.env.mean_rewards, theirs.env.bernoulli, theirs.policy, theirs.ints,
            theirs.floats, cut, theirs.states_buffer, theirs.times_buffer,
            theirs.delta_transitions, theirs.delta_rewards, theirs.checkpoints,
            theirs.progress_log, theirs.touched)
        for got, expected in zip((upload.transitions, upload.pairs, upload.reward_sums,
                                  upload.steps), want[2:], strict=True):
            np.testing.assert_array_equal(got, expected)
        for got, expected in zip(_state(ours), _state(theirs), strict=True):
            np.testing.assert_array_equal(got, expected)
        now = float(ours.floats[chunk.TIME])


def test_begin_epoch_refuses_tables_of_another_shape():
    a = _agent(riverswim(6), seed=0)
    with pytest.raises(ValueError, match="do not fit"):
        a.begin_epoch(1, np.zeros(5, dtype=np.int64), np.zeros((6, 2), dtype=np.int64))
    assert a.epoch == 0  # unchanged


def test_an_entry_computes_what_the_dispatcher_computes():
    a = _agent(riverswim(6), seed=1)
    a.begin_epoch(0, np.zeros(6, dtype=np.int64), np.zeros((6, 2), dtype=np.int64))
    b = _agent(riverswim(6), seed=1)
    b.begin_epoch(0, np.zeros(6, dtype=np.int64), np.zeros((6, 2), dtype=np.int64))
    entry = core.entry(core.advance, a.tables, 0.0, 0.0)
    assert entry is core.entry(core.advance, b.tables, 0.0, 0.0)  # one per type
    assert entry(a.tables, 30.0, 0.0) == core.advance(b.tables, 30.0, 0.0)
    for x, y in zip(_state(a), _state(b), strict=True):
        np.testing.assert_array_equal(x, y)
