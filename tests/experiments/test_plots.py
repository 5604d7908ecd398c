"""Figures built from real (small) runs of the reference engine."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure

import actorrl
from actorrl.experiments.plots import regret_figure, rounds_figure, save_figure
from actorrl.result import SimulationResult

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def results() -> list[SimulationResult]:
    mdp = actorrl.envs.riverswim(n_states=6)
    return [
        actorrl.simulate(mdp, algorithm=algorithm, agents=m, horizon=2000, seed=seed)
        for algorithm in ("dist-ucrl", "mod-ucrl2")
        for m in (1, 4)
        for seed in (0, 1)
    ]


def test_regret_figure_has_one_line_and_band_per_configuration(
    results: list[SimulationResult],
) -> None:
    fig = regret_figure(results, title="RiverSwim")
    ax = fig.axes[0]
    labels = [line.get_label() for line in ax.get_lines()]
    assert labels == ["dist-ucrl, M=1", "dist-ucrl, M=4", "mod-ucrl2, M=1", "mod-ucrl2, M=4"]
    assert len(ax.collections) == 4  # one shaded 95% CI per line
    mean = ax.get_lines()[1].get_ydata()
    expected = np.mean([r.average_regret for r in results[2:4]], axis=0)
    np.testing.assert_allclose(mean, expected)
    assert ax.get_title() == "RiverSwim"


def test_single_seed_has_no_band(results: list[SimulationResult]) -> None:
    ax = regret_figure(results[:1], pseudo=True).axes[0]
    assert len(ax.get_lines()) == 1 and len(ax.collections) == 0


def test_rounds_figure_plots_dist_ucrl_with_theorem2_bound(
    results: list[SimulationResult],
) -> None:
    fig = rounds_figure(results)
    assert isinstance(fig, Figure)
    ax = fig.axes[0]
    lines = ax.get_lines()
    assert [line.get_label() for line in lines if not line.get_label().startswith("_")] == [
        "M=1",
        "M=4",
        "Theorem 2 bound",
    ]
    rounds, bound = lines[2].get_ydata(), lines[3].get_ydata()
    assert np.all(rounds <= bound)
    assert bound[-1] == pytest.approx(results[2].theorem2_bound())
    assert rounds_figure([r for r in results if r.algorithm == "mod-ucrl2"]) is None


def test_save_figure_writes_png_and_pdf(tmp_path: Path, results: list[SimulationResult]) -> None:
    paths = save_figure(regret_figure(results), tmp_path / "regret")
    assert [p.name for p in paths] == ["regret.png", "regret.pdf"]
    assert paths[0].read_bytes()[:8] == PNG_MAGIC
    assert paths[1].read_bytes()[:5] == b"%PDF-"
