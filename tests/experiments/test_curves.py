"""The tidy curve file: one row per run, checkpoint and metric, read back by pandas."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

import actorrl
from actorrl.experiments import curves
from actorrl.experiments.curves import COLUMNS, METRICS, curve_columns, curves_file, write_curves
from actorrl.result import SimulationResult


@pytest.fixture(scope="module")
def results() -> list[SimulationResult]:
    mdp = actorrl.envs.riverswim(n_states=6)
    return [
        actorrl.simulate(mdp, algorithm=algorithm, agents=m, horizon=500, seed=seed, checkpoints=20)
        for algorithm in ("dist-ucrl", "mod-ucrl2")
        for m in (1, 2)
        for seed in (0, 1)
    ]


def rows_of(columns: dict[str, list[object]]) -> list[dict[str, object]]:
    values = zip(*columns.values(), strict=True)
    return [dict(zip(columns, row, strict=True)) for row in values]


def test_one_row_per_run_checkpoint_and_metric(results: list[SimulationResult]) -> None:
    columns = curve_columns(results, scenario="tiny")
    assert tuple(columns) == COLUMNS
    checkpoints = len(results[0].checkpoints)
    assert checkpoints == 20
    assert len(columns["value"]) == len(results) * (3 * checkpoints + 2)
    rows = rows_of(columns)
    run = results[6]  # mod-ucrl2, M=2, seed 0
    mine = [r for r in rows if r["variant"] == "mod-ucrl2, M=2" and r["seed"] == 0]
    assert [r["metric"] for r in mine] == [m for m in METRICS[:3] for _ in range(20)] + [
        "messages",
        "bytes",
    ]
    by_metric = {m: [r for r in mine if r["metric"] == m] for m in METRICS}
    assert [r["t"] for r in by_metric["regret"]] == run.checkpoints.tolist()
    np.testing.assert_allclose([r["value"] for r in by_metric["regret"]], run.average_regret)
    np.testing.assert_allclose([r["value"] for r in by_metric["pseudo_regret"]],
                               run.average_pseudo_regret)  # fmt: skip
    rounds = [r["value"] for r in by_metric["rounds"]]
    assert rounds[-1] == run.sync_rounds and rounds == sorted(rounds)
    assert [(r["t"], r["value"]) for r in by_metric["messages"]] == [(500.0, run.total_messages)]
    assert {r["scenario"] for r in rows} == {"tiny"}
    assert {(r["algorithm"], r["M"]) for r in mine} == {("mod-ucrl2", 2)}
    assert {r["network"] for r in rows} == {"central"} and {r["speeds"] for r in rows} == {""}


def test_csv_without_pyarrow_reads_back(
    tmp_path: Path, results: list[SimulationResult], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(curves, "has_pyarrow", lambda: False)
    path = write_curves(tmp_path, results, scenario="tiny")
    assert path == tmp_path / "curves.csv" == tmp_path / curves_file()
    with path.open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert tuple(rows[0]) == COLUMNS
    expected = rows_of(curve_columns(results, scenario="tiny"))
    assert len(rows) == len(expected)
    for got, want in zip(rows[::37], expected[::37], strict=True):
        assert got["variant"] == want["variant"] and got["metric"] == want["metric"]
        assert float(got["t"]) == want["t"] and float(got["value"]) == want["value"]
        assert int(got["seed"]) == want["seed"] and int(got["M"]) == want["M"]
    with pytest.raises(ValueError, match="needs pyarrow"):
        write_curves(tmp_path, results, format="parquet")
    with pytest.raises(ValueError, match="format must be"):
        write_curves(tmp_path, results, format="json")  # type: ignore[arg-type]


@pytest.mark.parametrize("format", ["csv", "parquet"])
def test_pandas_reads_the_file_directly(
    tmp_path: Path, results: list[SimulationResult], format: str
) -> None:
    pd = pytest.importorskip("pandas")
    if format == "parquet":
        pytest.importorskip("pyarrow")
    path = write_curves(tmp_path, results, scenario="tiny", format=format)  # type: ignore[arg-type]
    frame = pd.read_parquet(path) if format == "parquet" else pd.read_csv(path)
    assert tuple(frame.columns) == COLUMNS
    regret = frame[(frame.metric == "regret") & (frame.variant == "dist-ucrl, M=2")]
    mean = regret.groupby("t")["value"].mean().to_numpy()
    np.testing.assert_allclose(mean, np.mean([r.average_regret for r in results[2:4]], axis=0))


def test_polars_reads_the_file_directly(tmp_path: Path, results: list[SimulationResult]) -> None:
    pl = pytest.importorskip("polars")
    path = write_curves(tmp_path, results, format="csv")
    frame = pl.read_csv(path)
    assert tuple(frame.columns) == COLUMNS
    assert frame.height == len(results) * (3 * 20 + 2)
