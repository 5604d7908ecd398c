"""Expanding scenarios into runs, executing them (in process and in a pool), outputs."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from actorrl.experiments import RunError, RunSpec, expand, loads, run_all, write_outputs
from actorrl.experiments.scenario import EnvironmentSpec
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
    assert specs[2].simulate_kwargs() == {
        "algorithm": "dist-ucrl",
        "agents": 2,
        "horizon": 2000,
        "seed": 0,
        "engine": "reference",
        "checkpoints": 50,
    }
    assert specs[2].label() == "dist-ucrl M=2 seed=0"


def test_period_is_passed_only_to_periodic() -> None:
    text = SCENARIO.replace('"dist-ucrl", "mod-ucrl2"', '"periodic", "dist-ucrl"')
    specs = expand(loads(text + "period = 100\n"))
    assert specs[0].simulate_kwargs()["period"] == 100
    assert "period" not in specs[-1].simulate_kwargs()


def test_run_all_in_process_keeps_order_and_reports_progress(
    tiny_results: list[SimulationResult],
) -> None:
    specs = expand(loads(SCENARIO))
    assert [(r.algorithm, r.agents, r.seed) for r in tiny_results] == [
        (s.algorithm, s.agents, s.seed) for s in specs
    ]
    assert all(r.horizon == 2000 and r.checkpoints.shape == (50,) for r in tiny_results)
    done: list[str] = []
    run_all(specs[:2], on_done=lambda spec, result: done.append(spec.label()))
    assert done == ["dist-ucrl M=1 seed=0", "dist-ucrl M=1 seed=1"]


def test_pool_gives_the_same_results_in_the_same_order(
    tiny_results: list[SimulationResult],
) -> None:
    specs = expand(loads(SCENARIO))[1:4]
    done: list[str] = []
    pooled = run_all(specs, jobs=2, on_done=lambda spec, result: done.append(spec.label()))
    assert sorted(done) == sorted(s.label() for s in specs)
    for ours, theirs in zip(pooled, tiny_results[1:4], strict=True):
        assert (ours.algorithm, ours.agents, ours.seed) == (
            theirs.algorithm,
            theirs.agents,
            theirs.seed,
        )
        np.testing.assert_array_equal(ours.regret, theirs.regret)
        np.testing.assert_array_equal(ours.sync_times, theirs.sync_times)


def test_failed_run_raises_run_error_naming_it() -> None:
    bad = RunSpec(EnvironmentSpec("riverswim"), algorithm="ucrl2", agents=2, seed=0, horizon=10)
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
            "regret.png",
            "regret.pdf",
            "rounds.png",
            "rounds.pdf",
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
