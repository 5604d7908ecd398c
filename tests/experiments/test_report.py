"""report.md and the outputs written from a store alone."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import msgspec
import numpy as np
import pytest

from actorrl.experiments import (
    Store,
    StoreError,
    expand,
    load_dir,
    loads,
    render_report,
    run_sweep,
    summarize,
)
from actorrl.experiments.curves import curves_file
from actorrl.experiments.report import write_outputs
from actorrl.result import SimulationResult

SCENARIO = """
name = "tiny"
description = "a tiny sweep"
[environment]
kind = "riverswim"
n_states = 6
[run]
algorithms = ["dist-ucrl", "mod-ucrl2"]
agents = [1, 2]
seeds = 3
horizon = 500
checkpoints = 20
"""


@pytest.fixture(scope="module")
def stored(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("stored")
    run_sweep(loads(SCENARIO), out_dir=out)
    return out


def table_rows(report: str) -> list[list[str]]:
    lines = [line for line in report.splitlines() if line.startswith("| ")]
    return [[cell.strip() for cell in line.strip("|").split("|")] for line in lines]


def test_load_dir_reads_the_scenario_and_results(stored: Path) -> None:
    sweep = load_dir(stored)
    assert sweep.scenario["name"] == "tiny" and sweep.title == "a tiny sweep"
    assert (sweep.total, sweep.missing, len(sweep.results)) == (12, 0, 12)
    assert [(r.algorithm, r.agents, r.seed) for r in sweep.results] == [
        (s.algorithm, s.agents, s.seed) for s in expand(loads(SCENARIO))
    ]


def test_the_report_table_has_regret_ci_rounds_bound_messages_bytes(stored: Path) -> None:
    sweep = load_dir(stored)
    report = render_report(sweep.scenario, sweep.results, ["regret", "rounds"])
    header, *rows = table_rows(report)
    assert header == ["algorithm", "M", "seeds", "T", "regret/agent", "sync rounds",
                      "Thm 2 bound", "messages", "bytes"]  # fmt: skip
    summary = summarize(sweep.results)
    assert len(rows) == len(summary) == 4
    for cells, row in zip(rows, summary, strict=True):
        assert cells[:4] == [row.algorithm, str(row.agents), "3", "500"]
        assert cells[4] == f"{row.regret_mean:.1f} ± {row.regret_ci95:.1f}"
        assert cells[5] == f"{row.sync_rounds_mean:.1f} ({row.sync_rounds_max})"
        bound = "" if row.theorem2_bound is None else f"{row.theorem2_bound:.0f}"
        assert cells[6] == bound and (row.algorithm == "dist-ucrl") == bool(bound)
        assert cells[7:] == [f"{row.messages_mean:.0f}", f"{row.bytes_mean:.0f}"]
    assert report.startswith("# tiny\n\na tiny sweep\n")
    assert "- environment: `riverswim(n_states=6)`" in report
    assert "- runs: 12 finished of 12, read from `results.sqlite`" in report
    assert "- seeds: 0, 1, 2" in report or "- seeds: 0..2 (3)" in report
    assert f"`{curves_file()}` (every run's regret" in report
    assert "![Per-agent regret (Figure 1)](regret.png)" in report
    assert "([PDF](rounds.pdf))" in report and "latency.png" not in report
    scenario = report.split("```json\n")[1].split("```")[0]
    assert json.loads(scenario) == sweep.scenario
    assert "Incomplete" not in report


def test_one_seed_has_no_interval_and_missing_runs_are_announced(stored: Path) -> None:
    sweep = load_dir(stored)
    first = [r for r in sweep.results if r.seed == 0]
    report = render_report(sweep.scenario, first, [], missing=8)
    assert "**Incomplete sweep**: 8 of 12 runs are not in the store yet" in report
    assert "## Figures" not in report
    regret = [cells[4] for cells in table_rows(report)[1:]]
    assert regret and all("±" not in cell for cell in regret)


def fake_gossip(result: SimulationResult, topology: str, latency: float) -> SimulationResult:
    config = msgspec.structs.replace(result.config, mode="gossip", engine="actors",
                                     topology=topology, broadcast="spanning-tree",
                                     latency=latency, speeds=(1.0, 2.0))
    return dataclasses.replace(result, mode="gossip", engine="actors",
                               details={"topology": topology}, config=config,
                               speeds=np.array([1.0, 2.0]), bytes={"counts": 1234})  # fmt: skip


def test_the_table_names_network_latency_and_speeds_when_present(stored: Path) -> None:
    sweep = load_dir(stored)
    dist = [r for r in sweep.results if r.algorithm == "dist-ucrl" and r.agents == 2]
    runs = [fake_gossip(r, t, latency) for t in ("ring", "line") for latency in (0.0, 1.5)
            for r in dist]  # fmt: skip
    header, *rows = table_rows(render_report(sweep.scenario, runs, []))
    assert header[:5] == ["algorithm", "M", "network", "latency", "speeds"]
    assert [cells[2:5] for cells in rows] == [
        [f"{t} (tree)", latency, "1,2"] for t in ("ring", "line") for latency in ("0", "1.5")
    ]
    assert {cells[-1] for cells in rows} == {"1234"}


def test_write_outputs_from_the_store_alone(stored: Path, tmp_path: Path) -> None:
    sweep = load_dir(stored)
    written = write_outputs(tmp_path, sweep.scenario, sweep.results)
    assert [p.name for p in written] == [
        "scenario.json", "summary.csv", "runs.csv", curves_file(), "regret.png", "regret.pdf",
        "rounds.png", "rounds.pdf", "report.md",
    ]  # fmt: skip
    assert json.loads((tmp_path / "scenario.json").read_text()) == sweep.scenario
    assert "](rounds.png)" in (tmp_path / "report.md").read_text()


def test_load_dir_needs_a_started_sweep(tmp_path: Path) -> None:
    with pytest.raises(StoreError, match="has no results store"):
        load_dir(tmp_path)
    Store.create(tmp_path).close()
    with pytest.raises(StoreError, match="has no scenario yet: no sweep was started in it"):
        load_dir(tmp_path)
    scenario = loads(SCENARIO)
    with Store.create(tmp_path) as store:
        store.bind(scenario, expand(scenario))
    with pytest.raises(StoreError, match=r"holds no finished run of scenario 'tiny' \(0 of 12\)"):
        load_dir(tmp_path)
