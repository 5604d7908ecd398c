"""Figures built from real (small) runs of the reference engine."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import msgspec
import numpy as np
import pytest
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

import actorrl
from actorrl.experiments.intervals import bootstrap_mean, wilson
from actorrl.experiments.plots import (
    FIGURES,
    IDENTICAL_NOTE,
    contributions_figure,
    latency_figure,
    messages_bytes_figure,
    regret_figure,
    rounds_figure,
    save_figure,
    write_figures,
)
from actorrl.experiments.summary import latency_of, per_round, topology_label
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


def curve_lines(ax: Axes) -> list[Line2D]:
    return [line for line in ax.get_lines() if not line.get_label().startswith("_")]


def heading(fig: Figure) -> str:
    return fig.get_suptitle()


def test_regret_figure_merges_identical_curves_and_shades_bootstrap_intervals(
    results: list[SimulationResult],
) -> None:
    fig = regret_figure(results, title="RiverSwim")
    ax = fig.axes[0]
    lines = curve_lines(ax)
    # with one agent, dist-UCRL and mod-UCRL2 are the same algorithm: one line for both
    assert [line.get_label() for line in lines] == [
        "M=1: dist-ucrl = mod-ucrl2", "dist-ucrl, M=4", "mod-ucrl2, M=4"
    ]  # fmt: skip
    assert ax.get_legend().get_title().get_text() == IDENTICAL_NOTE
    bands = [c for c in ax.collections if isinstance(c, PolyCollection)]
    assert len(bands) == 3  # one shaded interval per line ...
    assert not [c for c in ax.collections if isinstance(c, LineCollection)]  # ... no bars
    curves = np.stack([r.average_regret for r in results[2:4]])  # dist-ucrl, M=4
    np.testing.assert_allclose(lines[1].get_ydata(), curves.mean(axis=0))
    interval = bootstrap_mean(curves)
    edges = np.concatenate([interval.low, interval.high])
    ys = bands[1].get_paths()[0].vertices[:, 1]
    assert np.min(np.abs(ys[:, None] - edges[None, :]), axis=1).max() < 1e-9
    assert np.all(ys >= curves.min() - 1e-9) and np.all(ys <= curves.max() + 1e-9)
    assert heading(fig) == ("Per-agent regret Δ(t)/M against t\n"
                            "RiverSwim · mean of 2 seeds; shaded: 95% bootstrap intervals")


def test_single_seed_has_no_band(results: list[SimulationResult]) -> None:
    fig = regret_figure(results[:1], pseudo=True)
    ax = fig.axes[0]
    assert len(ax.get_lines()) == 1 and len(ax.collections) == 0  # no band, no error bars
    assert heading(fig) == "Per-agent pseudo-regret against t\n1 seed: no interval"
    assert ax.get_legend().get_title().get_text() == ""


def test_rounds_figure_plots_dist_ucrl_with_theorem2_bound(
    results: list[SimulationResult],
) -> None:
    fig = rounds_figure(results)
    assert isinstance(fig, Figure)
    ax = fig.axes[0]
    lines = ax.get_lines()
    assert [line.get_label() for line in curve_lines(ax)] == ["M=1", "M=4", "Theorem 2 bound"]
    rounds, bound = lines[2].get_ydata(), lines[3].get_ydata()
    assert np.all(rounds <= bound)
    assert bound[-1] == pytest.approx(results[2].theorem2_bound())
    assert heading(fig).startswith("dist-UCRL's sync rounds against t, and Theorem 2's bound\n")
    assert rounds_figure([r for r in results if r.algorithm == "mod-ucrl2"]) is None


def test_large_times_get_a_power_of_ten_offset(results: list[SimulationResult]) -> None:
    long = [dataclasses.replace(r, checkpoints=r.checkpoints * 50.0) for r in results[:2]]
    fig = regret_figure(long)
    fig.canvas.draw()
    ax = fig.axes[0]
    assert "10^{5}" in ax.xaxis.get_offset_text().get_text()  # ×10⁵, not 1e5
    ticks = [t.get_text().removeprefix("$\\mathdefault{").removesuffix("}$")
             for t in ax.get_xticklabels()]  # fmt: skip
    assert ticks and all(abs(float(t.replace("−", "-"))) <= 1.2 for t in ticks)  # 0.2, not 20000


def test_save_figure_writes_png_and_pdf(tmp_path: Path, results: list[SimulationResult]) -> None:
    paths = save_figure(regret_figure(results), tmp_path / "regret")
    assert [p.name for p in paths] == ["regret.png", "regret.pdf"]
    assert paths[0].read_bytes()[:8] == PNG_MAGIC
    assert paths[1].read_bytes()[:5] == b"%PDF-"


# -- labels, and the figures of gossip sweeps, latency sweeps and heterogeneous fleets -----


def variant(result: SimulationResult, **options: object) -> SimulationResult:
    """``result`` relabelled as a gossip run on ``options["topology"]`` (and with the
    latency or speeds given; its regret raised by ``offset``), its configuration to match:
    the figures only read what a result says of itself."""
    changes: dict[str, object] = {}
    offset = float(options.pop("offset", 0.0))  # type: ignore[arg-type]
    if offset:  # a different trajectory: not merged with the original's
        changes.update(regret=result.regret + offset, pseudo_regret=result.pseudo_regret + offset)
    details = dict(result.details)
    if "speeds" in options:
        changes["speeds"] = np.asarray(options["speeds"], dtype=float)
        options["speeds"] = tuple(float(v) for v in options["speeds"])
    if "topology" in options:
        details["topology"] = options["topology"]
        options.update(mode="gossip", engine="actors")
        changes.update(mode="gossip", engine="actors", bytes={"counts": 100 * result.agents})
    config = msgspec.structs.replace(result.config, **options)
    return dataclasses.replace(result, details=details, config=config, **changes)


@pytest.fixture(scope="module")
def gossip(results: list[SimulationResult]) -> list[SimulationResult]:
    dist = [r for r in results if r.algorithm == "dist-ucrl"]  # M = 1, 4 x seeds 0, 1
    return [
        variant(r, topology=topology, latency=latency)
        for topology in ("ring", "star")
        for latency in (0.0, 2.0)
        for r in dist
    ]


def legend(ax: Axes) -> list[str]:
    return ax.get_legend_handles_labels()[1]


def series(ax: Axes, label: str) -> Line2D:
    """The data line of the error-bar series ``label``."""
    return next(c for c in ax.containers if c.get_label() == label).lines[0]


def test_identical_gossip_curves_are_drawn_once_with_a_note(
    gossip: list[SimulationResult],
) -> None:
    fig = regret_figure(gossip)  # four relabellings of the same runs for each M
    ax = fig.axes[0]
    labels = [label.replace("\n  ", " ") for label in legend(ax)]
    assert labels == [
        f"dist-ucrl, M={m}: ring, latency 0 = ring, latency 2 = star, latency 0 = star, latency 2"
        for m in (1, 4)
    ]
    assert all(len(line) <= 48 for label in legend(ax) for line in label.split("\n"))
    assert ax.get_legend().get_title().get_text() == IDENTICAL_NOTE
    assert len([c for c in ax.collections if isinstance(c, PolyCollection)]) == 2


def test_lines_are_labelled_by_everything_that_varies(results: list[SimulationResult]) -> None:
    dist = [r for r in results if r.algorithm == "dist-ucrl"]  # M = 1, 4 x seeds 0, 1
    runs = [variant(r, topology=topology, latency=latency, offset=k)
            for k, (topology, latency) in enumerate([("ring", 0.0), ("ring", 2.0),
                                                     ("star", 0.0), ("star", 2.0)])
            for r in dist]  # fmt: skip
    labels = legend(regret_figure(runs).axes[0])
    assert labels == [
        f"dist-ucrl, M={m}, {topology}, latency {latency}"
        for topology in ("ring", "star")
        for latency in (0, 2)
        for m in (1, 4)
    ]
    rounds = legend(rounds_figure(runs).axes[0])  # the same rounds: merged
    assert rounds[-1] == "Theorem 2 bound" and len(rounds) == 3
    lines = curve_lines(regret_figure(runs).axes[0])
    assert len({line.get_color() for line in lines}) == 8  # one colour per configuration


def test_speeds_and_algorithms_label_the_lines(results: list[SimulationResult]) -> None:
    fleet = [variant(r, speeds=[1.0, 2.0, 1.0, 1.0], offset=1.0) for r in results
             if r.agents == 4]  # fmt: skip
    mixed = [r for r in results if r.agents == 4] + fleet
    assert legend(regret_figure(mixed).axes[0]) == [
        "dist-ucrl, M=4, speeds 1",
        "mod-ucrl2, M=4, speeds 1",
        "dist-ucrl, M=4, speeds 1,2,1,1",
        "mod-ucrl2, M=4, speeds 1,2,1,1",
    ]


def test_learners_at_several_m_get_a_panel_per_m_and_a_colour_per_learner(
    results: list[SimulationResult],
) -> None:
    dist = [r for r in results if r.algorithm == "dist-ucrl"]  # M = 1, 4 x seeds 0, 1
    runs = [variant(r, label=name, learner=name, offset=k)
            for k, name in enumerate(("paper", "union")) for r in dist]  # fmt: skip
    fig = regret_figure(runs)
    assert [ax.get_title() for ax in fig.axes] == ["M=1", "M=4"]
    assert "one panel per M, each on its own scale" in heading(fig)
    colours = {}
    for ax, m in zip(fig.axes, (1, 4), strict=True):
        lines = curve_lines(ax)
        assert [line.get_label() for line in lines] == ["paper", "union"]
        for line, name in zip(lines, ("paper", "union"), strict=True):
            assert colours.setdefault(name, line.get_color()) == line.get_color()
            np.testing.assert_allclose(  # each panel draws its own M's runs
                line.get_ydata(),
                np.mean([r.average_regret for r in runs
                         if r.agents == m and r.config.label == name], axis=0))  # fmt: skip
        assert ax.get_ylim()[1] < 1.5 * max(line.get_ydata().max() for line in lines)
    assert colours["paper"] != colours["union"]
    shown = [[t.get_text() for t in ax.get_legend().get_texts()] for ax in fig.axes
             if ax.get_legend() is not None]  # fmt: skip
    assert shown == [["paper", "union"]]  # one legend, each name once
    # one M, or names that are all algorithms: one axes, a colour per M
    assert len(regret_figure([r for r in runs if r.agents == 4]).axes) == 1
    assert len(regret_figure(results).axes) == 1


def error_bars(ax: Axes, label: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The (values, lower ends, upper ends) of the series ``label``'s error bars."""
    container = next(c for c in ax.containers if c.get_label() == label)
    bars = container.errorbar if hasattr(container, "errorbar") else container
    segments = bars.lines[2][0].get_segments()
    values = (np.array([p.get_height() for p in container.patches])
              if hasattr(container, "patches") else bars.lines[0].get_ydata())  # fmt: skip
    return values, np.array([s[0][1] for s in segments]), np.array([s[1][1] for s in segments])


def test_messages_bytes_bars_have_bootstrap_intervals_inside_the_data(
    results: list[SimulationResult], gossip: list[SimulationResult]
) -> None:
    assert messages_bytes_figure(results) is None  # one network: nothing to compare
    runs = [r for r in gossip if latency_of(r) == 0.0]
    fig = messages_bytes_figure(runs)
    assert isinstance(fig, Figure)
    messages, data = fig.axes
    assert [t.get_text() for t in messages.get_xticklabels()] == ["ring", "star"]
    assert [t.get_text() for t in fig.legends[0].get_texts()] == ["M=1", "M=4"]
    assert heading(fig).startswith("Messages and bytes per sync round (after the first)")
    assert "error bars: 95% bootstrap intervals" in heading(fig)
    for m in (1, 4):
        values, low, high = error_bars(messages, f"M={m}")
        per_run = [[per_round(r)[0] for r in runs if r.agents == m and topology_label(r) == t]
                   for t in ("ring", "star")]  # fmt: skip
        np.testing.assert_allclose(values, [np.mean(v) for v in per_run])
        for v, lo, hi, mean in zip(per_run, low, high, values, strict=True):
            assert min(v) <= lo <= mean <= hi <= max(v)  # never below the data (or zero)
    assert data.patches[2].get_height() == pytest.approx(
        np.mean([per_round(r)[1] for r in runs if r.agents == 4 and topology_label(r) == "ring"])
    )
    assert messages.get_ylim()[0] == 0.0


def test_a_random_topology_gets_one_bar_per_graph_seed(
    results: list[SimulationResult],
) -> None:
    dist = [r for r in results if r.algorithm == "dist-ucrl" and r.agents == 4]
    runs = [variant(r, topology=t) for t in ("ring", "erdos-renyi") for r in dist]
    ticks = [t.get_text() for t in messages_bytes_figure(runs).axes[0].get_xticklabels()]
    assert ticks == ["ring", "erdos-renyi, graph seed 0", "erdos-renyi, graph seed 1"]
    assert heading(messages_bytes_figure(runs)).endswith(
        "a random graph: one bar per graph seed (one run, no interval)")


def test_latency_figure_plots_regret_and_rounds_at_t_against_latency(
    results: list[SimulationResult], gossip: list[SimulationResult]
) -> None:
    assert latency_figure(results) is None
    fig = latency_figure(gossip)
    regret, rounds = fig.axes
    assert heading(fig).startswith("Per-agent regret at T and sync rounds against the latency")
    assert regret.get_ylabel() == "per-agent regret at T"
    assert rounds.get_ylabel() == "sync rounds at T"
    assert legend(regret) == [f"dist-ucrl, M={m}, {t}" for t in ("ring", "star") for m in (1, 4)]
    line = series(regret, "dist-ucrl, M=4, star")
    assert list(line.get_xdata()) == [0.0, 2.0]
    group = [r for r in gossip if r.agents == 4 and topology_label(r) == "star"]
    at_2 = [r.average_regret[-1] for r in group if latency_of(r) == 2.0]
    assert line.get_ydata()[1] == pytest.approx(np.mean(at_2))
    values, low, high = error_bars(regret, "dist-ucrl, M=4, star")
    assert min(at_2) <= low[1] <= values[1] <= high[1] <= max(at_2)
    points = series(rounds, "dist-ucrl, M=4, star")
    assert points.get_ydata()[1] == pytest.approx(
        np.mean([r.sync_rounds for r in group if latency_of(r) == 2.0]))
    assert [t.get_text() for t in regret.get_xticklabels()] == ["0", "2"]


def test_contributions_figure_has_wilson_intervals_of_pooled_shares(
    results: list[SimulationResult],
) -> None:
    assert contributions_figure(results) is None  # all speeds 1
    speeds = [0.5, 1.0, 1.0, 2.0]
    fleet = [variant(r, speeds=speeds) for r in results if r.agents == 4]
    fig = contributions_figure(fleet)
    samples, requests = fig.axes
    assert sorted(legend(samples)) == ["dist-ucrl, M=4", "in proportion to speed", "mod-ucrl2, M=4"]
    assert "pooled over 2 seeds; error bars: 95% Wilson intervals" in heading(fig)
    dist = [r for r in fleet if r.algorithm == "dist-ucrl"]
    order = np.argsort(speeds, kind="stable")
    pooled = np.sum([r.triggers for r in dist], axis=0)[order]
    values, low, high = error_bars(requests, "dist-ucrl, M=4")
    np.testing.assert_allclose(values, pooled / pooled.sum())
    expected = wilson(pooled, np.full(4, pooled.sum()))
    np.testing.assert_allclose(low, expected.low)
    np.testing.assert_allclose(high, expected.high)
    assert np.all(low >= 0.0) and np.all(high <= 1.0)
    proportional = next(c for c in samples.collections if c.get_label() == "_proportional")
    heights = [segment[0][1] for segment in proportional.get_segments()]
    np.testing.assert_allclose(heights, np.sort(speeds) / sum(speeds))
    assert [t.get_text() for t in samples.get_xticklabels()] == [
        "0\nv=0.5", "1\nv=1", "2\nv=1", "3\nv=2"
    ]  # fmt: skip


def test_write_figures_writes_those_that_apply(
    tmp_path: Path, results: list[SimulationResult], gossip: list[SimulationResult]
) -> None:
    (tmp_path / "a").mkdir()
    names = {p.name for p in write_figures(tmp_path / "a", results)}
    assert names == {"regret.png", "regret.pdf", "rounds.png", "rounds.pdf"}
    (tmp_path / "b").mkdir()
    names = {p.stem for p in write_figures(tmp_path / "b", gossip, formats=("png",))}
    assert names == {"regret", "rounds", "messages_bytes", "latency"}
    assert set(FIGURES) == {"regret", "rounds", "messages_bytes", "latency", "contributions"}


def test_many_configurations_get_distinct_colours(results: list[SimulationResult]) -> None:
    many = [variant(r, latency=float(k), offset=k) for k in range(12) for r in results[:1]]
    lines = regret_figure(many).axes[0].get_lines()
    assert len({tuple(np.atleast_1d(line.get_color())) for line in lines}) == 12


def test_a_sweep_over_several_environments_gets_figures_per_environment(tmp_path):
    from actorrl.config import RunConfig
    from actorrl.envs.spec import EnvironmentSpec
    from actorrl.experiments.sweep import execute

    configs = [RunConfig(environment=EnvironmentSpec(kind, params, name), agents=m, horizon=300,
                         seed=s).checked()
               for kind, params, name in (("riverswim", {"n_states": 6}, "River Swim"),
                                          ("gridworld", {}, "grid"))
               for m in (1, 2) for s in (0, 1)]
    results = [execute(config) for config in configs]
    names = {p.name for p in write_figures(tmp_path, results, title="T", formats=("png",))}
    assert {"regret-river-swim.png", "regret-grid.png", "rounds-river-swim.png",
            "rounds-grid.png"} <= names
    assert not any(name.startswith("regret.") for name in names)


def test_the_docs_figures_are_those_regenerate_py_writes() -> None:
    """Every figure docs/ shows is written by docs/figures/regenerate.py (from a shipped
    scenario and a figure `actorrl run` draws for it), or is the live page's screenshot."""
    import importlib.util
    import re

    repo = Path(__file__).resolve().parents[2]
    spec = importlib.util.spec_from_file_location("regenerate", repo / "docs/figures/regenerate.py")
    assert spec is not None and spec.loader is not None
    regenerate = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(regenerate)
    written = {f"{name}.png" for copies in regenerate.FIGURES.values() for name in copies.values()}
    shown = {m for page in (repo / "docs").glob("*.md")
             for m in re.findall(r"\]\(figures/([^)]+\.png)\)", page.read_text())}  # fmt: skip
    assert shown == written | {"live-page.png"}
    assert {p.name for p in (repo / "docs/figures").glob("*.png")} == written | {"live-page.png"}
    for name, copies in regenerate.FIGURES.items():
        assert (repo / "scenarios" / f"{name}.toml").exists()
        assert {stem.split("-")[0] for stem in copies} <= set(FIGURES)
