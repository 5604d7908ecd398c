"""The ``actorrl`` command line.

Each subcommand is a small function registered on :data:`app`; user errors (a bad
scenario, a bad flag, a run rejecting its arguments) print one ``error: ...`` line on
stderr and exit with status 2, without a traceback.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated, NoReturn

import typer
from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

from actorrl.experiments import scenario as scenarios
from actorrl.experiments import summary, sweep
from actorrl.result import SimulationResult

USAGE_ERROR = 2

app = typer.Typer(
    name="actorrl",
    help="Communication-efficient parallel reinforcement learning (dist-UCRL).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_show_locals=False,
)


@app.callback()
def main() -> None:
    """Communication-efficient parallel reinforcement learning (dist-UCRL)."""


def fail(message: str) -> NoReturn:
    """Print ``error: message`` on stderr and exit with the usage-error status."""
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(USAGE_ERROR)


def _positive(flag: str, value: float | None) -> None:
    if value is not None and not value >= 1:
        fail(f"{flag} must be >= 1, got {value:g}")


# -- actorrl run ---------------------------------------------------------------------------


@app.command("run")
def run(
    scenario: Annotated[
        Path, typer.Argument(metavar="SCENARIO.toml", help="Scenario file (TOML) to sweep.")
    ],
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="Output directory (overrides output.dir).")
    ] = None,
    seeds: Annotated[
        int | None, typer.Option(help="Run seeds 0..N-1 (overrides run.seeds).")
    ] = None,
    horizon: Annotated[
        float | None, typer.Option(help="Simulated time T of every run (overrides run.horizon).")
    ] = None,
    jobs: Annotated[
        int | None,
        typer.Option("--jobs", "-j", help="Worker processes (default: one per CPU core)."),
    ] = None,
) -> None:
    """Run a scenario's sweep, print its summary, write tables and figures."""
    _positive("--jobs", jobs)
    spec = _load_scenario(scenario, out=out, seeds=seeds, horizon=horizon)
    out_dir = Path(spec.out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        fail(f"output directory {out_dir} exists and is not a directory")
    runs = sweep.expand(spec)
    workers = min(jobs or _cpu_count(), len(runs))
    results = _execute(runs, workers, spec.name)
    _stdout().print(summary.render_table(summary.summarize(results), title=spec.name))
    written = sweep.write_outputs(out_dir, spec, results)
    names = ", ".join(p.name for p in written)
    typer.echo(f"wrote {len(written)} files to {out_dir}: {names}", err=True)


def _cpu_count() -> int:
    """CPU cores this process may use."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return os.cpu_count() or 1


def _stdout() -> Console:
    """A console for results: at least 120 columns wide when writing to a file or pipe."""
    console = Console()
    if not console.is_terminal:
        console.width = max(console.width, 120)
    return console


def _load_scenario(
    path: Path, *, out: Path | None, seeds: int | None, horizon: float | None
) -> scenarios.Scenario:
    """The scenario at ``path`` with the command-line overrides applied."""
    _positive("--seeds", seeds)
    _positive("--horizon", horizon)
    try:
        return scenarios.load(path).with_overrides(seeds=seeds, horizon=horizon, out_dir=out)
    except scenarios.ScenarioError as exc:
        fail(str(exc))


def _execute(runs: list[sweep.RunSpec], jobs: int, name: str) -> list[SimulationResult]:
    """Run everything with a progress bar on stderr."""
    progress = Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("runs"),
        TimeElapsedColumn(),
        TextColumn("ETA"),
        TimeRemainingColumn(),
        console=Console(stderr=True),
    )
    with progress:
        task = progress.add_task(f"{name} ({jobs} job{'s' if jobs > 1 else ''})", total=len(runs))
        try:
            return sweep.run_all(runs, jobs=jobs, on_done=lambda *_: progress.advance(task))
        except sweep.RunError as exc:
            if not isinstance(exc.error, ValueError | TypeError):
                raise
            progress.stop()
            fail(str(exc))


from actorrl import cli_service  # noqa: E402,F401  (registers serve and agent)
