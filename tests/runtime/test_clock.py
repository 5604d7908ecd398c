"""Exact simulated time: the tick grid, and the runtime's step counts, ties and edges."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import actorrl
from actorrl.durations import exact_shares
from actorrl.envs import riverswim
from actorrl.runtime.clock import MAX_TICKS, GridOverflow, TimeGrid, decimal

MDP = riverswim(6)
DIVISORS_OF_1000 = [1, 2, 4, 5, 8, 10, 20, 25, 40, 50, 100, 125, 200, 250, 500, 1000]


def actors(speeds, horizon, **kwargs):
    return actorrl.simulate(MDP, agents=len(speeds), speeds=speeds, horizon=horizon,
                            engine="actors", **kwargs)


@settings(max_examples=300, deadline=None)
@given(st.integers(1, MAX_TICKS - 1), st.integers(1, 10**9))
def test_a_tick_sent_as_a_float_comes_back_exactly(k, per_unit):
    grid = TimeGrid(per_unit)
    if k / per_unit >= MAX_TICKS / per_unit:
        return
    assert grid.ticks(grid.time(float(k))) == k
    np.testing.assert_array_equal(grid.ticks_of(grid.times([float(k), 1.0])), [k, 1.0])


def test_the_grid_holds_the_speeds_steps_the_horizon_and_the_latency():
    grid = TimeGrid.build(True, [0.3, 1.0, 2.5, 4.0], 3000.0, (0.25,))
    assert grid.per_unit == math.lcm(3, 1, 5, 4, 4)  # numerators 3, 5, 2 (4 = 4/1); 1/4
    assert grid.step(0.3) == grid.per_unit * 10 / 3 and grid.step(2.5) == 24
    assert grid.ticks(3000.0) == 3000 * 60 and grid.ticks(0.25) == 15
    assert grid.floor(0.26) == 15 and grid.floor(0.2499) == 14
    assert grid.exact_time(grid.ticks(0.7 * 30)) == 21  # 0.7 * 30 as floats is 21.0
    assert not TimeGrid.build(False, [0.3], 10.0).exact


def test_speeds_mean_the_decimals_written():
    assert decimal(0.7) == Fraction(7, 10) and decimal(2.5) == Fraction(5, 2)
    assert decimal(1 / 3) == Fraction(3333333333333333, 10**16)
    assert exact_shares([0.1, 0.2, 0.7], samples=1e6) == [1, 2, 7]
    assert exact_shares([0.25, 4.0, 1.0], samples=1e6) == [1, 16, 4]


def test_the_issue_examples_have_exact_step_counts_and_no_sync_at_the_horizon():
    assert actors([1.0, 2.5], 6).steps.tolist() == [6, 15]
    np.testing.assert_array_equal(actors([0.3, 1, 1, 2.5, 4], 3000).steps,
                                  [900, 3000, 3000, 7500, 12000])
    assert actors([1.0, 0.7], 3000).steps.tolist() == [3000, 2100]
    res = actors([1.0, 0.7], 20)
    assert all(t < 20 for t in res.exact_times()) and res.steps.tolist() == [20, 14]


def check_steps_and_ties(res, speeds, horizon):
    """floor(v_i T) steps each, and each instant-model sync pools exactly the steps
    completed by its time: a step completing at the same instant belongs to it."""
    v = [decimal(s) for s in speeds]
    T = decimal(horizon)
    assert res.steps.tolist() == [math.floor(x * T) for x in v]
    for t, samples in zip(res.exact_times(), res.sync_samples, strict=True):
        assert samples == sum(math.floor(x * t) for x in v)


decimal_speeds = st.builds(lambda p, q: p / q, st.integers(1, 1000),
                           st.sampled_from(DIVISORS_OF_1000))


@settings(max_examples=40, deadline=None)
@given(st.lists(decimal_speeds, min_size=1, max_size=4),
       st.builds(lambda n, q: max(1.0, n / q), st.integers(1, 4000), st.sampled_from([1, 4, 100])))
def test_every_agent_makes_floor_vt_steps_and_equal_times_tie(speeds, horizon):
    if sum(speeds) * horizon > 200_000:
        horizon = max(1.0, math.floor(200_000 / sum(speeds)))
    res = actors(speeds, horizon)
    check_steps_and_ties(res, speeds, horizon)


@pytest.mark.parametrize(("speeds", "horizon"), [([1.0, 2.5], 600), ([1.0, 2.0, 0.7], 900),
                                                 ([0.3, 1, 1, 2.5, 4], 700),
                                                 ([1.5, 1.5, 0.6], 500.5)])
def test_syncs_pool_the_steps_that_tie_with_the_trigger(speeds, horizon):
    res = actors(speeds, horizon)
    assert res.sync_rounds > 10
    check_steps_and_ties(res, speeds, horizon)


def test_equal_speeds_are_the_reference_run_on_a_scaled_clock():
    ref = actorrl.simulate(MDP, agents=4, horizon=1000, seed=3)
    act = actors([2.5] * 4, 400, seed=3)
    assert [t * Fraction(5, 2) for t in act.exact_times()] == list(ref.sync_times)
    np.testing.assert_array_equal(act.policies, ref.policies)
    np.testing.assert_array_equal(act.sync_samples, ref.sync_samples)
    np.testing.assert_array_equal(act.triggers, ref.triggers)
    np.testing.assert_array_equal(act.steps, ref.steps)


@pytest.mark.parametrize(("speeds", "horizon", "latency"), [
    ([1 + 1e-6 * i for i in range(16)], 100_000, 0.0),
    ([1 / 3, 1.0], 1000, 0.0),
    ([0.7, 1.3], 1e15, 0.0),
    ([1.0, 2.0], 10, 1 / 3),
])
def test_speeds_without_an_exact_64_bit_grid_are_rejected_by_name(speeds, horizon, latency):
    with pytest.raises(GridOverflow, match=r"speeds \[.*\] with horizon .* no exact time grid"):
        actors(speeds, horizon, latency=latency)
    with pytest.raises(GridOverflow, match="fewer decimals"):
        actorrl.simulate(MDP, agents=len(speeds), speeds=speeds, horizon=horizon,
                         engine="actors", mode="gossip", latency=latency)


def test_random_durations_keep_float_time():
    res = actorrl.simulate(MDP, agents=2, horizon=500, engine="actors",
                           speeds=actorrl.durations.exponential([1 / 3, 1 + 1e-6]))
    assert res.ticks_per_unit == 0 and res.exact_times() == [Fraction(t) for t in res.sync_times]
