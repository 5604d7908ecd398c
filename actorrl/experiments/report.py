"""A sweep's output files, written from results alone: tables, figures and ``report.md``.

:func:`write_outputs` writes everything a sweep produces from its resolved scenario and
its results; :func:`load_dir` reads both back from a directory's results store, so
``actorrl plot DIR`` and ``actorrl report DIR`` regenerate the figures and the report
without the scenario file and without running anything.
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import msgspec

from actorrl.experiments import curves, plots, summary
from actorrl.experiments.store import STORE_NAME, Store, StoreError
from actorrl.result import SimulationResult

REPORT_NAME = "report.md"

_FIGURE_TITLES = {
    "regret": "Per-agent regret (Figure 1)",
    "rounds": "Sync rounds and Theorem 2's bound (Figure 2)",
    "messages_bytes": "Messages and bytes per sync round by network",
    "latency": "Regret and sync rounds against latency",
    "contributions": "Contributions of the agents of a heterogeneous fleet",
}


@dataclass(frozen=True)
class StoredSweep:
    """What a directory's store holds: the scenario bound last (file layout, as
    ``scenario.json``), the results of its finished runs in expansion order, and the
    number of its runs not finished yet."""

    directory: Path
    scenario: dict[str, Any]
    results: list[SimulationResult]
    total: int
    missing: int

    @property
    def title(self) -> str:
        return str(self.scenario.get("description") or self.scenario.get("name") or "")


def load_dir(directory: str | Path) -> StoredSweep:
    """Read a directory's store. :class:`StoreError` if it has none, or no finished run."""
    directory = Path(directory)
    with Store.open(directory) as store:
        scenario = store.scenario
        if scenario is None:
            raise StoreError(f"{store.path} has no scenario yet: no sweep was started in it")
        results = store.results()
        total = len(store.sweep)
        if not results:
            raise StoreError(
                f"{store.path} holds no finished run of scenario {scenario.get('name')!r} "
                f"(0 of {total}); run `actorrl run` on it first"
            )
        return StoredSweep(directory, scenario, results, total, total - len(results))


def write_outputs(
    out_dir: str | Path,
    scenario: dict[str, Any],
    results: Sequence[SimulationResult],
    *,
    missing: int = 0,
) -> list[Path]:
    """Write ``scenario.json``, ``summary.csv``, ``runs.csv``, the per-checkpoint curves
    (``curves.parquet``, or ``curves.csv`` without pyarrow), every figure that applies (PNG
    and PDF) and ``report.md`` to ``out_dir``; return the paths written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = [write_json(out / "scenario.json", scenario)]
    written.append(write_csv(out / "summary.csv", summary.summary_records(results)))
    written.append(write_csv(out / "runs.csv", [summary.run_record(r) for r in results]))
    written.append(curves.write_curves(out, results, scenario=str(scenario.get("name") or "")))
    title = str(scenario.get("description") or scenario.get("name") or "")
    figures = plots.write_figures(out, results, title=title)
    written += figures
    stems = list(dict.fromkeys(p.stem for p in figures))
    written.append(write_report(out, scenario, results, stems, missing=missing))
    return written


def write_report(
    out_dir: str | Path,
    scenario: dict[str, Any],
    results: Sequence[SimulationResult],
    figures: Sequence[str],
    *,
    missing: int = 0,
) -> Path:
    """Write ``report.md`` (see :func:`render_report`) and return its path."""
    path = Path(out_dir) / REPORT_NAME
    path.write_text(render_report(scenario, results, figures, missing=missing), encoding="utf-8")
    return path


def render_report(
    scenario: dict[str, Any],
    results: Sequence[SimulationResult],
    figures: Sequence[str],
    *,
    missing: int = 0,
) -> str:
    """The Markdown report: the summary table (per-agent regret mean ± 95% CI, sync
    rounds, Theorem 2's bound, messages, bytes), the ``figures`` (file stems of PNGs in
    the same directory, each with a link to its PDF) and the resolved scenario."""
    name = str(scenario.get("name") or "sweep")
    lines = [f"# {name}", ""]
    if scenario.get("description"):
        lines += [str(scenario["description"]), ""]
    tables = scenario.get("environments") or [scenario.get("environment") or {}]
    described = []
    for table in tables:
        table = dict(table)
        name, kind = table.pop("name", None), table.pop("kind", "?")
        args = ", ".join(f"{k}={v!r}" for k, v in table.items())
        described.append(f"{name + ': ' if name else ''}`{kind}({args})`")
    finished = len(results)
    lines += [
        f"- environment{'s' if len(tables) > 1 else ''}: {'; '.join(described)}",
        f"- runs: {finished} finished of {finished + missing}, read from `{STORE_NAME}`",
        f"- seeds: {_seeds(results)}",
        f"- data: `summary.csv` and `runs.csv` (values at T), `{curves.curves_file()}` (every "
        "run's regret, pseudo-regret and sync rounds at each checkpoint; long format)",
        "",
    ]
    if missing:
        lines += [
            f"> **Incomplete sweep**: {missing} of {finished + missing} runs are not in the "
            "store yet (the sweep was interrupted). The table and the figures cover the "
            f"{finished} finished runs; re-run `actorrl run` on the scenario to finish it.",
            "",
        ]
    lines += ["## Summary", "", *_summary_table(summary.summarize(results)), ""]
    lines += [
        "Per-agent regret Δ(T)/M at the horizon T: mean over seeds ± the half-width of its "
        "95% confidence interval (Student's t with seeds − 1 degrees of freedom; none for "
        "one seed). Sync rounds: mean over seeds, the initial one included, with the "
        "maximum in parentheses. Theorem 2's bound `1 + 2MAS + MAS log2(MT)` is given for "
        "dist-UCRL with the paper's trigger. Messages and bytes: mean totals of a run "
        "(the reference engine counts messages but serialises none: 0 bytes).",
        "",
    ]
    if figures:
        lines += ["## Figures", ""]
        for stem in figures:
            title = _FIGURE_TITLES.get(stem, stem)
            lines += [f"### {title}", "", f"![{title}]({stem}.png)", ""]
            lines += [f"{plots.FIGURES.get(stem, stem)} ([PDF]({stem}.pdf)).", ""]
    text = msgspec.json.format(msgspec.json.encode(scenario), indent=2).decode()
    lines += ["## Scenario", "", "The resolved scenario (`scenario.json`):", "", "```json"]
    lines += [text, "```", ""]
    return "\n".join(lines)


def _summary_table(rows: Sequence[summary.SummaryRow]) -> list[str]:
    extra: list[tuple[str, str, Any]] = []  # (header, alignment, cell)
    if len({row.environment for row in rows}) > 1:
        extra.append(("environment", ":--", lambda r: r.environment or ""))
    if any(row.mode != "central" for row in rows):
        extra.append(("network", ":--", _network))
    if any(row.latency for row in rows):
        extra.append(("latency", "--:", lambda r: f"{r.latency:g}"))
    if any(row.speeds is not None for row in rows):
        extra.append(("speeds", ":--", lambda r: r.speeds or "1"))
    if any(row.trigger != "paper" for row in rows):
        extra.append(("trigger", ":--", lambda r: r.trigger))
    header = ["algorithm", "M", *(name for name, _, _ in extra), "seeds", "T", "regret/agent",
              "sync rounds", "Thm 2 bound", "messages", "bytes"]  # fmt: skip
    align = [":--", "--:", *(a for _, a, _ in extra), *(["--:"] * 7)]
    out = ["| " + " | ".join(header) + " |", "|" + "|".join(align) + "|"]
    for row in rows:
        regret = f"{row.regret_mean:.1f}"
        if row.regret_ci95 is not None:
            regret += f" ± {row.regret_ci95:.1f}"
        cells = [
            row.algorithm,
            str(row.agents),
            *(cell(row) for _, _, cell in extra),
            str(row.seeds),
            _time(row.horizon),
            regret,
            f"{row.sync_rounds_mean:.1f} ({row.sync_rounds_max})",
            "" if row.theorem2_bound is None else f"{row.theorem2_bound:.0f}",
            f"{row.messages_mean:.0f}",
            f"{row.bytes_mean:.0f}",
        ]
        out.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return out


def _network(row: summary.SummaryRow) -> str:
    if row.mode != "gossip":
        return row.mode
    name = row.topology or "?"
    return f"{name} (tree)" if row.broadcast == "spanning-tree" else name


def _seeds(results: Sequence[SimulationResult]) -> str:
    seeds = sorted({r.seed for r in results})
    if seeds == list(range(seeds[0], seeds[-1] + 1)) and len(seeds) > 2:
        return f"{seeds[0]}..{seeds[-1]} ({len(seeds)})"
    return ", ".join(map(str, seeds))


def _time(t: float) -> str:
    return f"{t:.0f}" if float(t).is_integer() else f"{t:g}"


def write_json(path: Path, data: Any) -> Path:
    """``data`` as indented JSON."""
    path.write_bytes(msgspec.json.format(msgspec.json.encode(data), indent=2) + b"\n")
    return path


def write_csv(path: Path, records: Sequence[dict[str, Any]]) -> Path:
    """``records`` as CSV with a header (``None`` as an empty cell)."""
    with path.open("w", newline="", encoding="utf-8") as handle:
        if records:
            writer = csv.DictWriter(handle, fieldnames=list(records[0]))
            writer.writeheader()
            writer.writerows({k: "" if v is None else v for k, v in r.items()} for r in records)
    return path
