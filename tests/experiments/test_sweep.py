"""Expanding scenarios into runs, executing them (in process and in a pool), outputs."""

from __future__ import annotations

import csv
import json
import pickle
from pathlib import Path

import numpy as np
import pytest

from actorrl import durations, simulate
from actorrl.config import RunConfig
from actorrl.envs.spec import EnvironmentSpec
from actorrl.experiments import RunError, describe, expand, loads, run_all, write_outputs
from actorrl.experiments.curves import curves_file
from actorrl.experiments.sweep import cost
from actorrl.result import SimulationResult

SCENARIO = """
name = "tiny"
description = "tiny sweep"
[environment]
kind = "riverswim"
n_states = 6
[run]
algorithms = ["dist-ucrl", "mod-ucrl2"]
agents = [1, 2]
seeds = 2
horizon = 2000
checkpoints = 50
"""


@pytest.fixture(scope="module")
def tiny_results() -> list[SimulationResult]:
    return run_all(expand(loads(SCENARIO)))


def test_expand_is_algorithms_by_agents_by_seeds() -> None:
    specs = expand(loads(SCENARIO))
    assert [(s.algorithm, s.agents, s.seed) for s in specs] == [
        ("dist-ucrl", 1, 0),
        ("dist-ucrl", 1, 1),
        ("dist-ucrl", 2, 0),
        ("dist-ucrl", 2, 1),
        ("mod-ucrl2", 1, 0),
        ("mod-ucrl2", 1, 1),
        ("mod-ucrl2", 2, 0),
        ("mod-ucrl2", 2, 1),
    ]
    assert all(s.horizon == 2000 and s.engine == "reference" for s in specs)
    assert specs[2] == RunConfig(
        algorithm="dist-ucrl", agents=2, horizon=2000.0, seed=0, engine="reference",
        checkpoints=50, environment=EnvironmentSpec("riverswim", {"n_states": 6}),
    )
    assert describe(specs[2]) == "dist-ucrl M=2 seed=0"


def test_period_is_passed_only_to_periodic() -> None:
    text = SCENARIO.replace('"dist-ucrl", "mod-ucrl2"', '"periodic", "dist-ucrl"')
    specs = expand(loads(text + "period = 100\n"))
    assert specs[0].period == 100
    assert specs[-1].period is None


def test_run_all_in_process_keeps_order_and_reports_progress(
    tiny_results: list[SimulationResult],
) -> None:
    specs = expand(loads(SCENARIO))
    assert [(r.algorithm, r.agents, r.seed) for r in tiny_results] == [
        (s.algorithm, s.agents, s.seed) for s in specs
    ]
    assert all(r.horizon == 2000 and r.checkpoints.shape == (50,) for r in tiny_results)
    done: list[str] = []
    run_all(specs[:2], on_done=lambda spec, result: done.append(describe(spec)))
    assert done == ["dist-ucrl M=1 seed=0", "dist-ucrl M=1 seed=1"]


def test_pool_gives_the_same_results_in_the_same_order(
    tiny_results: list[SimulationResult],
) -> None:
    specs = expand(loads(SCENARIO))[1:4]
    done: list[str] = []
    pooled = run_all(specs, jobs=2, on_done=lambda spec, result: done.append(describe(spec)))
    assert sorted(done) == sorted(describe(s) for s in specs)
    for ours, theirs in zip(pooled, tiny_results[1:4], strict=True):
        assert (ours.algorithm, ours.agents, ours.seed) == (
            theirs.algorithm,
            theirs.agents,
            theirs.seed,
        )
        np.testing.assert_array_equal(ours.regret, theirs.regret)
        np.testing.assert_array_equal(ours.sync_times, theirs.sync_times)


def test_failed_run_raises_run_error_naming_it() -> None:
    bad = RunConfig(environment=EnvironmentSpec("riverswim"), algorithm="ucrl2", agents=2,
                    seed=0, horizon=10)
    with pytest.raises(RunError, match=r"run ucrl2 M=2 seed=0 failed: .*ucrl2") as info:
        run_all([bad])
    assert isinstance(info.value.error, ValueError)
    with pytest.raises(ValueError, match="jobs"):
        run_all([bad], jobs=0)


def test_write_outputs(tmp_path: Path, tiny_results: list[SimulationResult]) -> None:
    scenario = loads(SCENARIO)
    written = write_outputs(tmp_path / "out", scenario, tiny_results)
    names = sorted(p.name for p in written)
    assert names == sorted(
        [
            "scenario.json",
            "summary.csv",
            "runs.csv",
            curves_file(),
            "regret.png",
            "regret.pdf",
            "rounds.png",
            "rounds.pdf",
            "report.md",
        ]
    )
    assert all(p.stat().st_size > 0 for p in written)
    with (tmp_path / "out" / "summary.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert [(r["algorithm"], r["agents"], r["seeds"]) for r in rows] == [
        ("dist-ucrl", "1", "2"),
        ("dist-ucrl", "2", "2"),
        ("mod-ucrl2", "1", "2"),
        ("mod-ucrl2", "2", "2"),
    ]
    assert rows[0]["theorem2_bound"] and not rows[2]["theorem2_bound"]
    with (tmp_path / "out" / "runs.csv").open() as handle:
        assert len(list(csv.DictReader(handle))) == 8
    saved = json.loads((tmp_path / "out" / "scenario.json").read_text())
    assert saved == json.loads(json.dumps(scenario.to_dict()))


def test_no_rounds_figure_without_dist_ucrl(
    tmp_path: Path, tiny_results: list[SimulationResult]
) -> None:
    mod = [r for r in tiny_results if r.algorithm == "mod-ucrl2"]
    names = {p.name for p in write_outputs(tmp_path, loads(SCENARIO), mod)}
    assert "regret.png" in names and "rounds.png" not in names


ACTORS = """
name = "fleet"
description = "heterogeneous fleet"
[environment]
kind = "riverswim"
n_states = 6
[run]
algorithms = ["dist-ucrl"]
agents = [2]
seeds = 2
horizon = 3000
checkpoints = 50
engine = "actors"
latency = 0.5
[run.speeds]
model = "lognormal"
sigma = 0.4
values = [1.0, 2.0]
"""


@pytest.fixture(scope="module")
def fleet_results() -> list[SimulationResult]:
    return run_all(expand(loads(ACTORS)))


def test_expand_passes_engine_speeds_latency_and_trigger() -> None:
    specs = expand(loads(ACTORS))
    model = durations.lognormal(0.4, [1.0, 2.0])
    assert (specs[0].algorithm, specs[0].agents, specs[0].horizon, specs[0].seed) == (
        "dist-ucrl", 2, 3000.0, 0)
    assert (specs[0].engine, specs[0].checkpoints, specs[0].speeds, specs[0].latency) == (
        "actors", 50, model, 0.5)
    assert cost(specs[0]) == 3.0 * 3000  # agent-steps: the sum of the speeds times T
    text = ACTORS.replace('"dist-ucrl", "mod-ucrl2"', '"dist-ucrl"')
    text = text.split("[run.speeds]")[0] + 'speeds = [1, 3]\ntrigger = "speed-aware"\n'
    (spec, _) = expand(loads(text))
    assert spec.speeds == (1.0, 3.0)
    assert spec.trigger == "speed-aware"
    assert cost(spec) == 4.0 * 3000


def test_run_specs_pickle_for_the_process_pool() -> None:
    for text in (SCENARIO, ACTORS, ACTORS.split("[run.speeds]")[0] + "speeds = [1, 2]\n"):
        for spec in expand(loads(text)):
            copy = pickle.loads(pickle.dumps(spec))
            assert copy == spec and copy.to_builtins() == spec.to_builtins()


def test_actors_sweep_with_lognormal_speeds_and_latency(
    tmp_path: Path, fleet_results: list[SimulationResult]
) -> None:
    scenario = loads(ACTORS)
    assert [(r.algorithm, r.agents, r.seed, r.engine) for r in fleet_results] == [
        ("dist-ucrl", 2, seed, "actors") for seed in (0, 1)
    ]
    # the speeds, the duration model and the latency reached simulate
    mdp = scenario.environment.build()
    direct = simulate(
        mdp,
        algorithm="dist-ucrl",
        agents=2,
        horizon=3000,
        seed=1,
        engine="actors",
        speeds=durations.lognormal(0.4, [1.0, 2.0]),
        latency=0.5,
        checkpoints=50,
    )
    np.testing.assert_array_equal(fleet_results[1].regret, direct.regret)
    np.testing.assert_array_equal(fleet_results[1].sync_times, direct.sync_times)
    for result in fleet_results:  # agent 1 is twice as fast as agent 0
        assert abs(result.steps[0] - 3000) < 300 and abs(result.steps[1] - 6000) < 600

    write_outputs(tmp_path, scenario, fleet_results)
    with (tmp_path / "summary.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert [(r["algorithm"], r["agents"], r["engine"], r["mode"], r["seeds"]) for r in rows] == [
        ("dist-ucrl", "2", "actors", "central", "2"),
    ]
    for row in rows:
        assert float(row["horizon"]) == 3000.0
        assert row["regret_ci95"] and row["pseudo_regret_ci95"]
        assert float(row["sync_rounds_mean"]) >= 1 and float(row["messages_mean"]) > 0
    with (tmp_path / "runs.csv").open() as handle:
        runs = list(csv.DictReader(handle))
    assert len(runs) == 2 and {r["engine"] for r in runs} == {"actors"}
    saved = json.loads((tmp_path / "scenario.json").read_text())["run"]
    assert saved["engine"] == "actors" and saved["latency"] == 0.5
    assert saved["trigger"] == "paper"
    assert saved["speeds"] == {"model": "lognormal", "sigma": 0.4, "values": [1.0, 2.0]}


def test_actors_sweep_in_a_pool_matches_in_process(fleet_results: list[SimulationResult]) -> None:
    specs = expand(loads(ACTORS))
    pooled = run_all(specs[1:3], jobs=2)
    for ours, theirs in zip(pooled, fleet_results[1:3], strict=True):
        np.testing.assert_array_equal(ours.regret, theirs.regret)
        np.testing.assert_array_equal(ours.steps, theirs.steps)


def test_speed_aware_trigger_reaches_simulate() -> None:
    text = ACTORS.replace('"dist-ucrl", "mod-ucrl2"', '"dist-ucrl"').replace(
        "seeds = 2", "seeds = 1"
    )
    text = text.split("[run.speeds]")[0] + 'speeds = [1, 3]\ntrigger = "speed-aware"\n'
    (result,) = run_all(expand(loads(text)))
    direct = simulate(
        loads(text).environment.build(),
        agents=2,
        horizon=3000,
        engine="actors",
        speeds=[1, 3],
        latency=0.5,
        trigger="speed-aware",
        checkpoints=50,
    )
    np.testing.assert_array_equal(result.regret, direct.regret)
    np.testing.assert_array_equal(result.triggers, direct.triggers)
