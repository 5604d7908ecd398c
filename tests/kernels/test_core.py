"""The agent's compiled struct and its undo buffer: running ahead then cutting back at a
time leaves an agent exactly where running to that time does, for every stride."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from actorrl.envs import garnet, riverswim
from actorrl.kernels import chunk, core
from actorrl.kernels.step import CONSTANT, LOGNORMAL
from actorrl.runtime import messages as msg
from actorrl.runtime.agent import AgentCore, Environment
from actorrl.runtime.clock import TimeGrid
from actorrl.solve import optimal_gain

MDPS = [riverswim(6), garnet(7, 3, 3, seed=4)]


def _agent(mdp, seed: int, kind: int = CONSTANT, stride: int = chunk.STRIDE,
           buffer_size: int = 2) -> AgentCore:
    env = Environment.build(mdp.transitions, mdp.rewards, mdp.initial,
                            mdp.deterministic_rewards, optimal_gain(mdp))
    grid = TimeGrid(10) if kind == CONSTANT else TimeGrid(1, exact=False)
    agent = AgentCore(1, env, seed, kind, 0.5 if kind == CONSTANT else 1.3, 0.7, 2, 1,
                      grid.ticks_of([3.0, 50.0, 400.0]), buffer_size=buffer_size, grid=grid)
    agent.stride = stride
    agent._bind()
    return agent


def _assert_equal(x: AgentCore, y: AgentCore) -> None:
    """The same position, counts and regret records (not the undo buffer, nor the epoch's
    tentative visits: the epoch ends at a cut). Sums that had steps added and taken
    back may differ in their last bits; records past the next checkpoint are rewritten
    before they are read."""
    for exact in ("ints", "floats", "delta_transitions"):
        np.testing.assert_array_equal(getattr(x, exact), getattr(y, exact))
    np.testing.assert_array_equal(x.progress_log[:2], y.progress_log[:2])
    np.testing.assert_allclose(x.progress_log[2:], y.progress_log[2:], rtol=1e-12,
                               atol=1e-12)
    np.testing.assert_allclose(x.delta_rewards, y.delta_rewards, rtol=1e-12, atol=1e-12)
    recorded = int(x.progress_log[0])
    for records in ("regret", "pseudo_regret"):
        np.testing.assert_allclose(getattr(x, records)[:recorded],
                                   getattr(y, records)[:recorded], rtol=1e-12, atol=1e-12)


def test_the_struct_shares_its_arrays_both_ways():
    a = _agent(riverswim(6), seed=3)
    a.begin_epoch(0, np.ones(6, dtype=np.int64), np.zeros((6, 2), dtype=np.int64))
    assert (a.policy == 1).all()  # written by the compiled begin_epoch, read here
    a.trigger_scale = 5  # written here, read by the kernel
    a.advance(100.0)
    assert a.ints[chunk.STEP] > 0 and a.epoch_visits.sum() == a.ints[chunk.BUFFERED]


@settings(max_examples=80, deadline=None)
@given(mdp=st.sampled_from(MDPS), seed=st.integers(0, 2**32 - 1),
       kind=st.sampled_from([CONSTANT, LOGNORMAL]), stride=st.sampled_from([1, 2, 5, 16]),
       epochs=st.lists(st.tuples(st.lists(st.floats(0.1, 600.0), min_size=1, max_size=4),
                                 st.floats(0.0, 1.0), st.booleans()),
                       min_size=1, max_size=5))
def test_running_ahead_then_cutting_back_equals_running_to_the_cut(mdp, seed, kind,
                                                                   stride, epochs):
    """Epoch after epoch, an agent runs windows ahead (each final up to the previous
    window's end, as the coordinator sends them), then is cut at a time in its last
    window (often a step's completion time); another agent of the same seed only ever
    runs to the cuts. Their positions, counts, regret records and uploads stay equal
    (the buffer of 2 marks grows)."""
    ahead, direct = _agent(mdp, seed, kind, stride), _agent(mdp, seed, kind)
    rng = np.random.default_rng(seed)
    start = 0.0
    for epoch, (windows, where, snap) in enumerate(epochs):
        policy = rng.integers(0, mdp.n_actions, mdp.n_states)
        visits = rng.integers(0, 30, (mdp.n_states, mdp.n_actions))
        ahead.begin_epoch(epoch, policy, visits)
        direct.begin_epoch(epoch, policy, visits)
        final, until = start, start
        for length in windows:  # in ticks
            final, until = until, until + length
            ahead.advance(until, final)
        cut = final + where * (until - final)
        if snap and kind == CONSTANT:  # a cut at a step's completion (the runtime's case)
            step = ahead.floats[chunk.STEP_TICKS]
            cut = max(final, step * np.floor(cut / step))
        kept, upload, size = ahead.cut_and_take(cut)
        direct.advance(cut, start)
        kept_direct, upload_direct, _ = direct.cut_and_take(cut)
        assert kept == kept_direct
        assert msg_equal(upload, upload_direct)
        # Bernoulli rewards: integral sums, so the kernel counts the encoding exactly
        assert mdp.deterministic_rewards or size == len(msg.encode(upload))
        _assert_equal(ahead, direct)
        start = ahead.time
    ahead.cut(start)
    _assert_equal(ahead, direct)


def msg_equal(x, y) -> bool:
    return (x.steps == y.steps and np.array_equal(x.transitions, y.transitions)
            and np.array_equal(x.pairs, y.pairs)
            and np.array_equal(x.reward_sums, y.reward_sums))


def test_begin_epoch_refuses_tables_of_another_shape():
    a = _agent(riverswim(6), seed=0)
    with pytest.raises(ValueError, match="do not fit"):
        a.begin_epoch(1, np.zeros(5, dtype=np.int64), np.zeros((6, 2), dtype=np.int64), 9)
    assert a.epoch == 0 and a.trigger_scale == 2  # unchanged


def test_an_entry_computes_what_the_dispatcher_computes():
    a, b = _agent(riverswim(6), seed=1), _agent(riverswim(6), seed=1)
    for agent in (a, b):
        agent.begin_epoch(0, np.zeros(6, dtype=np.int64), np.zeros((6, 2), dtype=np.int64))
    entry = core.entries(a.tables).advance
    assert entry is core.entries(b.tables).advance  # one per type
    assert entry(a.tables, 300.0, 0.0) == core.advance(b.tables, 300.0, 0.0)
    _assert_equal(a, b)
