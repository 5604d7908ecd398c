"""Figures of a sweep (matplotlib, Agg canvas; no pyplot global state).

Pure functions of a list of :class:`~actorrl.result.SimulationResult` (fresh, or read
back from a store): each returns a :class:`~matplotlib.figure.Figure`, or ``None`` when
the sweep has nothing to show in it; :func:`save_figure` writes one, :func:`write_figures`
all that apply.

Every interval is a 95% interval that stays in the quantity's range: the seeded
percentile bootstrap of the mean over seeds (:func:`~actorrl.experiments.intervals.
bootstrap_mean`), or for a share the Wilson score interval of the pooled counts. Each
figure encodes its intervals one way only (shaded bands for curves, error bars for
points and bars), and its heading says what it shows.

Lines are labelled by the algorithm, ``M`` and every other setting that varies among the
results plotted (network, latency, speeds, trigger, engine, T), so that two configurations
never share a label. A colour stands for one configuration of the settings besides the
algorithm and learner; the configuration's name (algorithm, or label such as a learner's)
is the line style, except that names other than algorithms at several M get a regret
panel per M and a colour each. Configurations whose curves are equal for
every seed are drawn once, under one label that names them all (``M=1: dist-ucrl =
mod-ucrl2``).
"""

from __future__ import annotations

import dataclasses
import textwrap
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import msgspec
import numpy as np
from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import FixedLocator, NullLocator, ScalarFormatter

from actorrl.config import RANDOM_TOPOLOGIES
from actorrl.experiments.intervals import Interval, bootstrap_mean, wilson
from actorrl.experiments.summary import (
    colour_key,
    config_label,
    config_of,
    environment_label,
    group_key,
    group_results,
    is_heterogeneous,
    latency_of,
    network_label,
    per_round,
    varying_fields,
)
from actorrl.result import SimulationResult, theorem2_bound

LINESTYLES = {"dist-ucrl": "-", "mod-ucrl2": "--", "ucrl2": ":", "periodic": "-."}
DASHES: tuple[Any, ...] = ("-", "--", "-.", (0, (5, 1, 1, 1, 1, 1)), (0, (8, 2)),
                           (0, (3, 1, 1, 1, 1, 1, 1, 1)), (0, (12, 2, 2, 2)))  # fmt: skip
"""Line styles of configuration names that are not (all) algorithms, e.g. learners (no
dotted one: dotted is Theorem 2's bound)."""
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")
IDENTICAL_NOTE = "a = b: curves equal for every seed, drawn once"
"""The legend title of a figure in which identical curves were merged."""
_LABEL_WIDTH = 48
"""Legend labels longer than this wrap onto further lines."""
_HEADING_WIDTH = 100
"""A heading's context and aggregation share a line up to this many characters."""

Curve = Callable[[SimulationResult], np.ndarray]

FIGURES: dict[str, str] = {
    "regret": "Per-agent regret vs t, mean over seeds with its 95% bootstrap interval "
              "shaded (the paper's Figure 1); learners or labels at several M: a panel "
              "per M",
    "rounds": "Sync rounds of dist-UCRL vs t, mean over seeds with its 95% bootstrap "
              "interval shaded, and Theorem 2's bound (Figure 2)",
    "messages_bytes": "Messages and bytes per sync round by network and M, mean over seeds "
                      "with 95% bootstrap intervals; a random topology has one bar per graph "
                      "(per seed)",
    "latency": "Per-agent regret at T and sync rounds against the latency, mean over seeds "
               "with 95% bootstrap intervals",
    "contributions": "Each agent's share of the samples and of the sync requests, pooled "
                     "over seeds with 95% Wilson intervals, against its share of the speed",
}  # fmt: skip
"""The figures :func:`write_figures` may write (file stem: what it shows)."""


@dataclass(frozen=True)
class _Line:
    """One curve to draw: the configurations it stands for and its values."""

    members: list[SimulationResult]  # the first run of each configuration
    grid: np.ndarray
    interval: Interval


def regret_figure(
    results: Sequence[SimulationResult], *, pseudo: bool = False, title: str | None = None
) -> Figure:
    """Per-agent average regret vs simulated time (the paper's Figure 1).

    One line per configuration (identical ones merged): the mean over seeds with its 95%
    bootstrap interval shaded. ``pseudo=True`` plots the expected-reward (pseudo) regret.
    ``title`` is a context line under the heading (e.g. the scenario and environment).
    A comparison of configurations named other than by their algorithm (learners, labels)
    at several fleet sizes gets one panel per M, each on its own scale, a colour per name.
    """
    curve: Curve = (lambda r: r.average_pseudo_regret) if pseudo else (lambda r: r.average_regret)
    quantity = "pseudo-regret" if pseudo else "regret Δ(t)/M"
    sizes = sorted({r.agents for r in results})
    names = {config_of(r).name for r in results}
    by_size = len(sizes) > 1 and not all(name in LINESTYLES for name in names)
    if by_size:
        fig, axes = _new_row(len(sizes))
        parts = [[r for r in results if r.agents == m] for m in sizes]
    else:
        fig, one = _new_figure()
        axes, parts = [one], [list(results)]
    merged = False
    for ax, part, m in zip(axes, parts, sizes if by_size else [None], strict=True):
        lines = _lines(part, curve)
        merged |= any(len(line.members) > 1 for line in lines)
        if by_size:
            _draw_lines(ax, lines, results, always=("algorithm",), by_name=True)
            ax.set_title(f"M={m}", fontsize="medium")
        else:
            _draw_lines(ax, lines, results)
        ax.set_xlabel("time t")
        _readable(ax, "x")
        _readable(ax, "y")
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel(f"per-agent {quantity}")
    detail = _over_seeds(results, "shaded")
    if by_size:
        detail += "; one panel per M, each on its own scale"
    _heading(fig, f"Per-agent {quantity} against t", title, detail)
    _legend(fig, axes[-1], merged=merged, panels=axes if by_size else None)
    return fig


def rounds_figure(
    results: Sequence[SimulationResult], *, title: str | None = None
) -> Figure | None:
    """Sync rounds vs simulated time of the dist-UCRL runs, per configuration (identical
    ones merged), the mean over seeds with its 95% bootstrap interval shaded, with
    Theorem 2's bound (dotted, in the colour of its line; where it applies).

    Returns ``None`` when there is no dist-UCRL run.
    """
    runs = [r for r in results if r.algorithm == "dist-ucrl"]
    if not runs:
        return None
    fig, ax = _new_figure()
    lines = _lines(runs, _rounds_curve)
    colours = _draw_lines(ax, lines, runs, always=("M",))
    drawn: set[tuple[int, int, int, float]] = set()
    for line, colour in zip(lines, colours, strict=True):
        first = line.members[0]
        if not first.theorem2_applies:
            continue
        rate = first.agents if first.speeds is None else float(np.sum(first.speeds))
        bound_key = (first.agents, first.n_states, first.n_actions, rate)
        if bound_key in drawn:
            continue
        drawn.add(bound_key)
        bound = [theorem2_bound(first.agents, first.n_states, first.n_actions, rate * t)
                 for t in line.grid]  # fmt: skip  (samples by time t: M t at unit speeds)
        ax.plot(line.grid, bound, color=colour, linestyle=":", linewidth=1.0,
                label="_bound")  # fmt: skip
    if drawn:
        ax.plot([], [], color="gray", linestyle=":", label="Theorem 2 bound")
    ax.set_yscale("log")
    ax.set_xlabel("time t")
    ax.set_ylabel("synchronisation rounds (log scale)")
    _readable(ax, "x")
    ax.grid(True, alpha=0.3)
    _heading(fig, "dist-UCRL's sync rounds against t, and Theorem 2's bound", title,
             _over_seeds(runs, "shaded"))  # fmt: skip
    _legend(fig, ax, merged=any(len(line.members) > 1 for line in lines))
    return fig


def messages_bytes_figure(
    results: Sequence[SimulationResult], *, title: str | None = None
) -> Figure | None:
    """Bars of messages and bytes per sync round (after the first), by network (central,
    or a gossip topology) and M, mean over seeds with 95% bootstrap intervals.

    A random topology (Erdős–Rényi, random regular) is a different graph for each seed:
    it gets one bar per graph, labelled with its seed (one run each, so no interval).
    Returns ``None`` unless the results span several networks.
    """
    if len({network_label(r) for r in results}) < 2:
        return None
    shown = [f for f in varying_fields(results) if f != "network"]
    series: dict[str, dict[str, list[SimulationResult]]] = {}
    for result in results:
        label = config_label(result, shown, always=("M",))
        series.setdefault(label, {}).setdefault(_network_of(result), []).append(result)
    networks = list(dict.fromkeys(_network_of(r) for r in results))
    fig, axes = _new_panels()
    colors = _palette(len(series))
    width = 0.8 / len(series)
    x = np.arange(len(networks))
    for ax, index, what in ((axes[0], 0, "messages"), (axes[1], 1, "bytes")):
        for s, (label, by_network) in enumerate(series.items()):
            means, below, above = [], [], []
            for network in networks:
                runs = by_network.get(network, [])
                values = [v for r in runs if (v := per_round(r)[index]) is not None]
                mean, low, high = _point(values)
                means.append(mean)
                below.append(mean - low)
                above.append(high - mean)
            ax.bar(x - 0.4 + width * (s + 0.5), means, width, yerr=[below, above],
                   capsize=2.5, color=colors[s], label=label)  # fmt: skip
        ax.set_xticks(x, networks, rotation=35 if len(networks) > 3 else 0,
                      ha="right" if len(networks) > 3 else "center")  # fmt: skip
        ax.set_ylabel(f"{what} per sync round")
        ax.set_ylim(bottom=0)
        _readable(ax, "y")
        ax.grid(True, axis="y", alpha=0.3)
    _legend(fig, axes[0], below=True)
    detail = _over_seeds(results, "error bars")
    if any(_network_of(r) != network_label(r) for r in results):
        detail += "; a random graph: one bar per graph seed (one run, no interval)"
    _heading(fig, "Messages and bytes per sync round (after the first), by network", title,
             detail)  # fmt: skip
    return fig


def latency_figure(
    results: Sequence[SimulationResult], *, title: str | None = None
) -> Figure | None:
    """Per-agent regret at T (left) and sync rounds (right) against the latency
    (broadcast, or per hop in gossip mode), one line per configuration of the other
    settings, mean over seeds with 95% bootstrap intervals.

    Returns ``None`` unless the latency varies among the results.
    """
    latencies = sorted({latency_of(r) for r in results})
    if len(latencies) < 2:
        return None
    shown = [f for f in varying_fields(results) if f != "latency"]
    lines: dict[str, dict[float, list[SimulationResult]]] = {}
    for result in results:
        points = lines.setdefault(config_label(result, shown), {})
        points.setdefault(latency_of(result), []).append(result)
    fig, axes = _new_panels()
    colors = _palette(len(lines))
    panels = ((axes[0], "per-agent regret at T", lambda r: float(r.average_regret[-1])),
              (axes[1], "sync rounds at T", lambda r: float(r.sync_rounds)))  # fmt: skip
    for ax, ylabel, value in panels:
        for i, (label, points) in enumerate(lines.items()):
            xs = sorted(points)
            stats = [_point([value(r) for r in points[x]]) for x in xs]
            means = np.array([m for m, _, _ in stats])
            errors = [means - [lo for _, lo, _ in stats], [hi for _, _, hi in stats] - means]
            ax.errorbar(xs, means, yerr=errors, color=colors[i],
                        marker=MARKERS[i % len(MARKERS)], capsize=3, label=label)  # fmt: skip
        modes = {r.mode for r in results}
        where = {"central": "broadcast latency", "gossip": "per-hop latency (gossip)"}
        xlabel = where[modes.pop()] if len(modes) == 1 else "latency (per hop in gossip)"
        ax.set_ylabel(ylabel)
        if latencies[0] >= 0 and latencies[-1] > 20 * max(min(x for x in latencies if x > 0), 1):
            ax.set_xscale("symlog", linthresh=1.0, linscale=0.5)
            xlabel += " (symmetric log scale)"
        ax.set_xlabel(xlabel)
        ax.xaxis.set_major_locator(FixedLocator(latencies))
        ax.xaxis.set_minor_locator(NullLocator())
        ax.set_xticklabels([f"{x:g}" for x in latencies])
        _readable(ax, "y")
        ax.grid(True, alpha=0.3)
    _legend(fig, axes[0], below=True)
    _heading(fig, "Per-agent regret at T and sync rounds against the latency", title,
             _over_seeds(results, "error bars"))  # fmt: skip
    return fig


def contributions_figure(
    results: Sequence[SimulationResult], *, title: str | None = None
) -> Figure | None:
    """For heterogeneous fleets: each agent's share of the samples (left) and of the sync
    requests (right), agents ordered by speed, pooled over seeds (the agent's count over
    every seed out of the fleet's) with its 95% Wilson interval; the black bar is the
    share in proportion to speed, ``v_i / sum(v)``.

    Returns ``None`` unless some run has agents of different speeds.
    """
    fleets = [r for r in results if is_heterogeneous(r)]
    if not fleets:
        return None
    groups = group_results(fleets)
    styles = _styles(fleets)
    fig, axes = _new_panels(sharey=True)
    speed_sets = {tuple(np.sort(np.asarray(g[0].speeds, dtype=float))) for g in groups.values()}
    width = 0.6 / len(groups)
    for g, (key, group) in enumerate(groups.items()):
        label, color, _ = styles[key]
        speeds = np.asarray(group[0].speeds, dtype=float)
        order = np.argsort(speeds, kind="stable")
        x = np.arange(speeds.size) - 0.3 + width * (g + 0.5)
        for ax, counts in ((axes[0], "steps"), (axes[1], "triggers")):
            pooled = np.sum([np.asarray(getattr(r, counts), dtype=float) for r in group], axis=0)
            if pooled.sum() <= 0:
                continue
            share = wilson(pooled[order], np.full(speeds.size, pooled.sum()))
            ax.errorbar(x, share.estimate, yerr=[share.estimate - share.low,
                                                 share.high - share.estimate],
                        color=color, marker=MARKERS[g % len(MARKERS)], linestyle="none",
                        capsize=3, label=label)  # fmt: skip
            ax.hlines(speeds[order] / speeds.sum(), x - width / 2, x + width / 2,
                      color="black", linewidth=1.5, label="_proportional")  # fmt: skip
    agents = max(g[0].agents for g in groups.values())
    if len(speed_sets) == 1:
        ticks = [f"{i}\nv={v:g}" for i, v in enumerate(next(iter(speed_sets)))]
        xlabel = "agents from slowest to fastest (v: speed)"
    else:
        ticks = [str(i) for i in range(agents)]
        xlabel = "agents from slowest to fastest"
    for ax, what in ((axes[0], "samples (steps)"), (axes[1], "sync requests (triggers)")):
        ax.set_xticks(np.arange(agents), ticks)
        ax.set_xlabel(xlabel)
        ax.set_title(what, fontsize="medium")
        ax.grid(True, axis="y", alpha=0.3)
    axes[0].set_ylim(bottom=0)
    axes[0].set_ylabel("share of the fleet's total")
    axes[0].plot([], [], color="black", linewidth=1.5, label="in proportion to speed")
    _legend(fig, axes[0], below=True)
    seeds = sorted({len(g) for g in groups.values()})
    _heading(fig, "Each agent's share of the samples and of the sync requests", title,
             f"pooled over {_count(seeds, 'seed')}; error bars: 95% Wilson intervals")
    return fig


def all_figures(
    results: Sequence[SimulationResult], *, title: str | None = None
) -> dict[str, Figure]:
    """Every figure of :data:`FIGURES` that applies to ``results``, by file stem."""
    builders = {
        "regret": regret_figure,
        "rounds": rounds_figure,
        "messages_bytes": messages_bytes_figure,
        "latency": latency_figure,
        "contributions": contributions_figure,
    }
    figures = {}
    for stem, build in builders.items():
        fig = build(results, title=title)
        if fig is not None:
            figures[stem] = fig
    return figures


def write_figures(
    out_dir: str | Path,
    results: Sequence[SimulationResult],
    *,
    title: str | None = None,
    formats: Sequence[str] = ("png", "pdf"),
) -> list[Path]:
    """Write every figure that applies as ``DIR/<stem>.png`` and ``.pdf``; the paths.

    Each figure's context line is ``title · environment``. A sweep over several
    environments gets one set of figures per environment, ``DIR/<stem>-<environment>.png``
    (its name in lower case, spaces as hyphens): their scales differ, so one axis would
    hide all but the largest.
    """
    out = Path(out_dir)
    by_environment: dict[str | None, list[SimulationResult]] = {}
    for result in results:
        by_environment.setdefault(environment_label(result), []).append(result)
    written: list[Path] = []
    for environment, part in by_environment.items():
        suffix = ""
        if len(by_environment) > 1 and environment is not None:
            suffix = "-" + "-".join(environment.lower().split())
        context = " · ".join(text for text in (title, environment) if text) or None
        for stem, fig in all_figures(part, title=context).items():
            written += save_figure(fig, out / f"{stem}{suffix}", formats)
    return written


def save_figure(
    fig: Figure, stem: str | Path, formats: Sequence[str] = ("png", "pdf")
) -> list[Path]:
    """Write ``fig`` as ``stem.png``, ``stem.pdf``, ... and return the paths."""
    paths = [Path(stem).with_suffix(f".{fmt}") for fmt in formats]
    for path in paths:
        fig.savefig(path, dpi=150, bbox_inches="tight")
    return paths


# -- curves: identical ones merged ---------------------------------------------------------


def _lines(results: Sequence[SimulationResult], curve: Curve) -> list[_Line]:
    """One :class:`_Line` per configuration, configurations whose curves are equal for
    every seed (same seeds, same checkpoints, same values) merged into one."""
    merged: dict[tuple[object, ...], _Line] = {}
    for group in group_results(results).values():
        grid = np.asarray(group[0].checkpoints, dtype=float)
        curves = np.stack([_on_grid(r, curve, grid) for r in group])
        identity = (tuple(r.seed for r in group), grid.tobytes(), curves.tobytes())
        if identity in merged:
            merged[identity].members.append(group[0])
        else:
            merged[identity] = _Line([group[0]], grid, bootstrap_mean(curves))
    return list(merged.values())


def _draw_lines(
    ax: Axes,
    lines: Sequence[_Line],
    results: Sequence[SimulationResult],
    *,
    always: Sequence[str] = ("algorithm", "M"),
    by_name: bool = False,
) -> list[str]:
    """Draw each line with its shaded interval; return their colours (styles as
    :func:`_styles` gives them for all of ``results``)."""
    styles = _styles(results, always=always, by_name=by_name)
    shown = [f for f in varying_fields(results) if not (by_name and f == "M")]
    colours = []
    for line in lines:
        first = line.members[0]
        _, colour, linestyle = styles[group_key(first)]
        label = _merged_label(line.members, shown, always)
        ax.plot(line.grid, line.interval.estimate, color=colour, linestyle=linestyle,
                label=label)  # fmt: skip
        if line.interval.low is not None and line.interval.high is not None:
            ax.fill_between(line.grid, line.interval.low, line.interval.high, color=colour,
                            alpha=0.2, linewidth=0, label="_interval")  # fmt: skip
        colours.append(colour)
    return colours


def _merged_label(
    members: Sequence[SimulationResult], shown: Sequence[str], always: Sequence[str]
) -> str:
    """The label of a line: its configuration's, or for configurations merged because
    their curves are identical, what they share and then each one's own settings joined
    by ``=`` (``M=1: dist-ucrl = mod-ucrl2``), wrapped to :data:`_LABEL_WIDTH`."""
    if len(members) == 1:
        return config_label(members[0], shown, always=always)
    differ = varying_fields(members)
    common = config_label(members[0], [f for f in shown if f not in differ],
                          always=[f for f in always if f not in differ])  # fmt: skip
    each = " = ".join(config_label(m, differ, always=()) for m in members)
    text = f"{common}: {each}" if common else each
    return "\n".join(textwrap.wrap(text, _LABEL_WIDTH, subsequent_indent="  "))


# -- helpers -------------------------------------------------------------------------------


def _styles(
    results: Sequence[SimulationResult], *, always: Sequence[str] = ("algorithm", "M"),
    by_name: bool = False,
) -> dict[str, tuple[str, Any, Any]]:
    """(label, colour, line style) of each configuration: one colour per configuration of
    the settings other than the algorithm and learner, one line style per configuration
    name (the algorithm's own, :data:`LINESTYLES`, when every name is an algorithm; else
    :data:`DASHES` in order of appearance). ``by_name`` swaps the two (panels per M):
    a colour per name, a line style per configuration of the other settings but M."""
    shown = varying_fields(results)
    groups = group_results(results)
    names = list(dict.fromkeys(config_of(group[0]).name for group in groups.values()))
    colour_of: Callable[[SimulationResult], str] = _colour_key
    dash_of: Callable[[SimulationResult], str] = _name
    if by_name:
        colour_of, dash_of = _name, partial(_colour_key, any_size=True)
    colour_keys = list(dict.fromkeys(colour_of(group[0]) for group in groups.values()))
    dash_keys = list(dict.fromkeys(dash_of(group[0]) for group in groups.values()))
    palette = _palette(len(colour_keys))
    if not by_name and all(name in LINESTYLES for name in names):
        dashes: dict[str, Any] = {name: LINESTYLES[name] for name in names}
    else:
        dashes = {key: DASHES[i % len(DASHES)] for i, key in enumerate(dash_keys)}
    styles = {}
    for key, group in groups.items():
        first = group[0]
        label = config_label(first, shown, always=always)
        colour = palette[colour_keys.index(colour_of(first))]
        styles[key] = (label, colour, dashes[dash_of(first)])
    return styles


def _colour_key(result: SimulationResult, *, any_size: bool = False) -> str:
    """A configuration apart from its algorithm, learner and label (and its M with
    ``any_size``): the settings a colour stands for."""
    config = msgspec.structs.replace(config_of(result), learner="paper", learner_params={})
    if any_size:
        config = msgspec.structs.replace(config, agents=1)
    return colour_key(dataclasses.replace(result, config=config))


def _name(result: SimulationResult) -> str:
    """The configuration's name: its label, or its algorithm and learner."""
    return config_of(result).name


def _palette(n: int) -> list[Any]:
    """``n`` distinct colours: matplotlib's default cycle, then tab20, then viridis."""
    if n <= 10:
        return [f"C{i}" for i in range(n)]
    if n <= 20:
        cmap = colormaps["tab20"]
        return [cmap(i) for i in range(n)]
    cmap = colormaps["viridis"]
    return [cmap(i / (n - 1)) for i in range(n)]


def _network_of(result: SimulationResult) -> str:
    """The network of a run in the bar figure: a random topology names its graph's seed."""
    label = network_label(result)
    if result.mode == "gossip" and config_of(result).topology in RANDOM_TOPOLOGIES:
        label += f", graph seed {result.seed}"
    return label


def _point(values: Sequence[float]) -> tuple[float, float, float]:
    """Mean of ``values`` with its 95% bootstrap interval (the mean twice for one value;
    NaN for none)."""
    if not values:
        return np.nan, np.nan, np.nan
    interval = bootstrap_mean(np.asarray(values, dtype=float))
    mean = float(interval.estimate)
    if interval.low is None or interval.high is None:
        return mean, mean, mean
    return mean, float(interval.low), float(interval.high)


def _over_seeds(results: Sequence[SimulationResult], encoding: str) -> str:
    """``mean of 5 seeds; shaded: 95% bootstrap interval`` (or ``... 1 seed, no interval``)."""
    seeds = sorted({len(group) for group in group_results(results).values()})
    if seeds == [1]:
        return "1 seed: no interval"
    return f"mean of {_count(seeds, 'seed')}; {encoding}: 95% bootstrap intervals"


def _count(values: Sequence[int], noun: str) -> str:
    if len(values) == 1:
        return f"{values[0]} {noun}{'s' if values[0] != 1 else ''}"
    return f"{values[0]}–{values[-1]} {noun}s"


def _rounds_curve(result: SimulationResult) -> np.ndarray:
    return result.rounds_until(result.checkpoints).astype(float)


def _on_grid(result: SimulationResult, curve: Curve, grid: np.ndarray) -> np.ndarray:
    """``curve(result)`` at the times ``grid`` (interpolated if its checkpoints differ)."""
    values = np.asarray(curve(result), dtype=float)
    times = np.asarray(result.checkpoints, dtype=float)
    if times.shape == grid.shape and np.array_equal(times, grid):
        return values
    return np.interp(grid, times, values)


def _new_figure() -> tuple[Figure, Axes]:
    """A figure with one axes, room on the right for the legend."""
    fig = Figure(figsize=(8.8, 4.6), layout="constrained")
    FigureCanvasAgg(fig)
    return fig, fig.add_subplot()


def _new_panels(*, sharey: bool = False) -> tuple[Figure, list[Axes]]:
    """A figure with two axes side by side."""
    fig = Figure(figsize=(10.0, 4.6), layout="constrained")
    FigureCanvasAgg(fig)
    return fig, list(fig.subplots(1, 2, sharey=sharey, squeeze=False)[0])


def _new_row(n: int) -> tuple[Figure, list[Axes]]:
    """A figure with ``n`` axes side by side, each on its own y scale."""
    fig = Figure(figsize=(3.6 * n + 2.4, 4.6), layout="constrained")
    FigureCanvasAgg(fig)
    return fig, list(fig.subplots(1, n, sharex=True, squeeze=False)[0])


def _heading(fig: Figure, what: str, context: str | None, detail: str) -> None:
    """The figure's heading: what it shows, then the context and how it is aggregated
    (on one line if they fit, else on two)."""
    lines = [what]
    if context and len(context) + len(detail) <= _HEADING_WIDTH:
        lines.append(f"{context} · {detail}")
    else:
        lines += [text for text in (context, detail) if text]
    fig.suptitle("\n".join(lines), fontsize="medium")


def _legend(fig: Figure, ax: Axes, *, merged: bool = False, below: bool = False,
            panels: Sequence[Axes] | None = None) -> None:
    """The legend of ``ax``'s labelled artists (or of every axes of ``panels``, each
    label once), outside the axes so that it never hides data: to the right of ``ax``,
    or ``below`` the figure's axes in columns."""
    handles, labels = [], []
    for each in panels or [ax]:
        for handle, label in zip(*each.get_legend_handles_labels(), strict=True):
            if label not in labels:
                handles.append(handle)
                labels.append(label)
    if not handles:
        return
    title = IDENTICAL_NOTE if merged else None
    if below:
        fig.legend(handles, labels, loc="outside lower center", ncols=min(len(handles), 4),
                   fontsize="small", title=title, title_fontsize="small")  # fmt: skip
    else:
        ax.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.02, 1.0),
                  borderaxespad=0.0, fontsize="small", title=title,
                  title_fontsize="small")  # fmt: skip


def _readable(ax: Axes, axis: str) -> None:
    """Large tick values as a shared power of ten shown once (``×10⁵``), not ``1e5``."""
    formatter = ScalarFormatter(useMathText=True)
    formatter.set_powerlimits((-3, 4))
    (ax.xaxis if axis == "x" else ax.yaxis).set_major_formatter(formatter)
