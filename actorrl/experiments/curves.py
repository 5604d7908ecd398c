"""A sweep's curves as one tidy table: a row per run, checkpoint and metric.

:func:`curve_columns` turns results into the long-format columns :data:`COLUMNS`;
:func:`write_curves` writes them as ``curves.parquet`` when pyarrow is importable and as
``curves.csv`` otherwise, both of which pandas and polars read directly.

The metrics (:data:`METRICS`): ``regret`` and ``pseudo_regret`` are per agent
(``Δ(t)/M``, the quantity of the figures and of ``runs.csv``) and ``rounds`` counts the
syncs by ``t``, the initial one included, at every checkpoint; ``messages`` and ``bytes``
are counted per run, not per checkpoint, so they have one row each, at ``t = T``.
"""

from __future__ import annotations

import csv
import importlib.util
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np

from actorrl.experiments.summary import (
    config_fields,
    config_label,
    environment_label,
    network_label,
    speeds_label,
    varying_fields,
)
from actorrl.result import SimulationResult

CURVES_NAME = "curves"
"""File stem of the curve file in a sweep's output directory."""

COLUMNS: tuple[str, ...] = (
    "scenario", "environment", "variant", "algorithm", "M", "network", "latency", "speeds",
    "trigger", "engine", "T", "seed", "t", "metric", "value",
)  # fmt: skip
"""The columns of the curve table, in order. ``variant`` is the configuration's label in
the figures (``dist-ucrl, M=4``), unique per configuration of the sweep; ``speeds`` is
empty for unit speeds."""

METRICS: tuple[str, ...] = ("regret", "pseudo_regret", "rounds", "messages", "bytes")
"""The metrics, in the order their rows appear for each run."""

Format = Literal["auto", "parquet", "csv"]


def has_pyarrow() -> bool:
    """Whether pyarrow is importable (then :func:`write_curves` writes Parquet)."""
    return importlib.util.find_spec("pyarrow") is not None


def curves_file(format: Format = "auto") -> str:
    """The name :func:`write_curves` gives the file: ``curves.parquet`` or ``curves.csv``."""
    parquet = format == "parquet" or (format == "auto" and has_pyarrow())
    return f"{CURVES_NAME}.{'parquet' if parquet else 'csv'}"


def curve_columns(
    results: Sequence[SimulationResult], *, scenario: str = ""
) -> dict[str, list[Any]]:
    """The long-format table of ``results`` as columns (see :data:`COLUMNS`), runs in
    order, each with its metrics in :data:`METRICS` order."""
    shown = varying_fields(results)
    columns: dict[str, list[Any]] = {name: [] for name in COLUMNS}
    for result in results:
        fields = config_fields(result)
        run = {
            "scenario": scenario,
            "environment": environment_label(result) or "",
            "variant": config_label(result, shown),
            "algorithm": fields["algorithm"],
            "M": int(result.agents),
            "network": network_label(result),
            "latency": float(fields["latency"]),
            "speeds": speeds_label(result) or "",
            "trigger": result.trigger,
            "engine": result.engine,
            "T": float(result.horizon),
            "seed": int(result.seed),
        }
        times = np.asarray(result.checkpoints, dtype=float)
        horizon = np.array([float(result.horizon)])
        for metric, t, values in (
            ("regret", times, result.average_regret),
            ("pseudo_regret", times, result.average_pseudo_regret),
            ("rounds", times, result.rounds_until(times)),
            ("messages", horizon, [result.total_messages]),
            ("bytes", horizon, [result.total_bytes]),
        ):
            for name, value in run.items():
                columns[name].extend([value] * len(t))
            columns["t"].extend(t.tolist())
            columns["metric"].extend([metric] * len(t))
            columns["value"].extend(np.asarray(values, dtype=float).tolist())
    return columns


def write_curves(
    out_dir: str | Path,
    results: Sequence[SimulationResult],
    *,
    scenario: str = "",
    format: Format = "auto",
) -> Path:
    """Write the curve table of ``results`` to ``out_dir/curves.parquet`` (``format``
    ``"auto"`` with pyarrow importable, or ``"parquet"``) or ``out_dir/curves.csv``; the
    path. ``ValueError`` for ``"parquet"`` without pyarrow or an unknown format."""
    if format not in ("auto", "parquet", "csv"):
        raise ValueError(f"format must be 'auto', 'parquet' or 'csv', got {format!r}")
    if format == "parquet" and not has_pyarrow():
        raise ValueError("format 'parquet' needs pyarrow (pip install pyarrow)")
    columns = curve_columns(results, scenario=scenario)
    path = Path(out_dir) / curves_file(format)
    if path.suffix == ".parquet":
        return _write_parquet(path, columns)
    return _write_csv(path, columns)


def _write_parquet(path: Path, columns: dict[str, list[Any]]) -> Path:
    import pyarrow as pa
    import pyarrow.parquet as pq

    pq.write_table(pa.table(columns), path)
    return path


def _write_csv(path: Path, columns: dict[str, list[Any]]) -> Path:
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(COLUMNS)
        writer.writerows(zip(*(columns[name] for name in COLUMNS), strict=True))
    return path
