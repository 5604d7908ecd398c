"""Figures of a sweep (matplotlib, Agg canvas; no pyplot global state).

Pure functions of a list of :class:`~actorrl.result.SimulationResult`: each returns a
:class:`~matplotlib.figure.Figure`, :func:`save_figure` writes it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from actorrl.experiments.summary import group_results, mean_ci_curve
from actorrl.result import SimulationResult, theorem2_bound

LINESTYLES = {"dist-ucrl": "-", "mod-ucrl2": "--", "ucrl2": ":", "periodic": "-."}
Curve = Callable[[SimulationResult], np.ndarray]


def regret_figure(
    results: Sequence[SimulationResult], *, pseudo: bool = False, title: str | None = None
) -> Figure:
    """Per-agent average regret vs simulated time (the paper's Figure 1).

    One line per (algorithm, M): the mean over seeds with a shaded 95% CI.
    ``pseudo=True`` plots the expected-reward (pseudo) regret instead.
    """
    fig, ax = _new_figure()
    curve: Curve = (lambda r: r.average_pseudo_regret) if pseudo else (lambda r: r.average_regret)
    colors = _agent_colors(results)
    for group in group_results(results).values():
        first = group[0]
        _band(ax, group, curve, colors[first.agents], first.algorithm, _label(first))
    ax.set_xlabel("time step t")
    ax.set_ylabel("per-agent pseudo regret" if pseudo else "per-agent regret Δ(t)/M")
    _finish(ax, title)
    return fig


def rounds_figure(
    results: Sequence[SimulationResult], *, title: str | None = None
) -> Figure | None:
    """Sync rounds vs simulated time of the dist-UCRL runs, per M, with Theorem 2's bound.

    Returns ``None`` when there is no dist-UCRL run.
    """
    runs = [r for r in results if r.algorithm == "dist-ucrl"]
    if not runs:
        return None
    fig, ax = _new_figure()
    colors = _agent_colors(runs)
    for group in group_results(runs).values():
        first = group[0]
        color = colors[first.agents]
        grid = _band(ax, group, _rounds_curve, color, first.algorithm, f"M={first.agents}")
        if first.theorem2_applies:
            rate = first.agents if first.speeds is None else float(first.speeds.sum())
            bound = [theorem2_bound(first.agents, first.n_states, first.n_actions, rate * t)
                     for t in grid]  # samples by time t: M t at unit speeds
            ax.plot(grid, bound, color=color, linestyle=":", linewidth=1.0)
    ax.plot([], [], color="gray", linestyle=":", label="Theorem 2 bound")
    ax.set_yscale("log")
    ax.set_xlabel("time step t")
    ax.set_ylabel("synchronisation rounds")
    _finish(ax, title)
    return fig


def save_figure(
    fig: Figure, stem: str | Path, formats: Sequence[str] = ("png", "pdf")
) -> list[Path]:
    """Write ``fig`` as ``stem.png``, ``stem.pdf``, ... and return the paths."""
    paths = [Path(stem).with_suffix(f".{fmt}") for fmt in formats]
    for path in paths:
        fig.savefig(path, dpi=150, bbox_inches="tight")
    return paths


def _rounds_curve(result: SimulationResult) -> np.ndarray:
    return result.rounds_until(result.checkpoints).astype(float)


def _band(
    ax: Axes,
    group: Sequence[SimulationResult],
    curve: Curve,
    color: str,
    algorithm: str,
    label: str,
) -> np.ndarray:
    """Plot the mean of ``curve`` over ``group`` with its 95% CI; return the time grid."""
    grid = np.asarray(group[0].checkpoints, dtype=float)
    curves = np.stack([_on_grid(r, curve, grid) for r in group])
    mean, half = mean_ci_curve(curves)
    linestyle = LINESTYLES.get(algorithm, "-")
    ax.plot(grid, mean, color=color, linestyle=linestyle, label=label)
    if half is not None:
        ax.fill_between(grid, mean - half, mean + half, color=color, alpha=0.2, linewidth=0)
    return grid


def _on_grid(result: SimulationResult, curve: Curve, grid: np.ndarray) -> np.ndarray:
    """``curve(result)`` at the times ``grid`` (interpolated if its checkpoints differ)."""
    values = np.asarray(curve(result), dtype=float)
    times = np.asarray(result.checkpoints, dtype=float)
    if times.shape == grid.shape and np.array_equal(times, grid):
        return values
    return np.interp(grid, times, values)


def _agent_colors(results: Sequence[SimulationResult]) -> dict[int, str]:
    agents = sorted({r.agents for r in results})
    return {m: f"C{i % 10}" for i, m in enumerate(agents)}


def _label(result: SimulationResult) -> str:
    return f"{result.algorithm}, M={result.agents}"


def _new_figure() -> tuple[Figure, Axes]:
    fig = Figure(figsize=(6.4, 4.4), layout="constrained")
    FigureCanvasAgg(fig)
    return fig, fig.add_subplot()


def _finish(ax: Axes, title: str | None) -> None:
    if title:
        ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    ax.ticklabel_format(axis="x", style="sci", scilimits=(0, 4))
