"""The ``actorrl`` command line.

Each subcommand is a small function registered on :data:`app`; user errors (a bad
scenario, a bad flag, a run rejecting its arguments) print one ``error: ...`` line on
stderr and exit with status 2, without a traceback. Only typer is imported up front:
numpy, numba, matplotlib and aiohttp load inside the commands that need them, so
``actorrl --help`` stays fast.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, NoReturn

import typer
from typer.core import TyperGroup

if TYPE_CHECKING:
    from typer._click.exceptions import ClickException
else:
    try:  # typer >= 0.22 vendors click
        from typer._click.exceptions import ClickException
    except ImportError:  # pragma: no cover - older typer uses click itself
        from click.exceptions import ClickException

if TYPE_CHECKING:
    from collections.abc import Callable, Sequence

    from rich.console import Console

    from actorrl.config import RunConfig
    from actorrl.experiments import report as report_
    from actorrl.experiments import scenario as scenarios
    from actorrl.result import SimulationResult

USAGE_ERROR = 2


class OneLineErrors(TyperGroup):
    """A command group whose parsing errors (a bad number, an unknown option, a missing
    argument) are one ``error: ...`` line on stderr instead of a usage panel."""

    def main(self, args: Sequence[str] | None = None, prog_name: str | None = None,
             complete_var: str | None = None, standalone_mode: bool = True,
             windows_expand_args: bool = True, **extra: Any) -> Any:
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, standalone_mode,
                                windows_expand_args=windows_expand_args, **extra)
        try:
            code = super().main(args, prog_name, complete_var, False,
                                windows_expand_args=windows_expand_args, **extra)
        except ClickException as exc:
            ctx = getattr(exc, "ctx", None)
            if type(exc).__name__ == "NoArgsIsHelpError" and ctx is not None:
                typer.echo(ctx.get_help())
                sys.exit(exc.exit_code)
            where = f" (see `{ctx.command_path} --help`)" if ctx is not None else ""
            message = " ".join(exc.format_message().split())
            typer.echo(f"error: {message}{where}", err=True)
            sys.exit(exc.exit_code)
        except typer.Abort:
            typer.echo("aborted", err=True)
            sys.exit(1)
        sys.exit(code if isinstance(code, int) else 0)


app = typer.Typer(
    name="actorrl",
    cls=OneLineErrors,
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


def need(module: str, extra: str, what: str) -> None:
    """Refuse (one line) before any work if ``module`` of the ``extra`` is not installed
    (the command imports it soon anyway)."""
    import importlib

    try:
        importlib.import_module(module)
    except ImportError:
        fail(f"{what} needs the '{extra}' extra ({module} is not installed): "
             f"pip install 'actorrl[{extra}]'")


def first_run_notice() -> None:
    """Say on stderr that kernels are about to compile, if numba's cache is cold."""
    from actorrl import kernel_cache

    if kernel_cache.is_cold():
        typer.echo(kernel_cache.notice(), err=True)


def _cannot_write(flag: str, path: Path, exc: OSError) -> NoReturn:
    reason = exc.strerror or str(exc)
    fail(f"{flag} {path}: cannot write there ({reason}); pick a writable directory")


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
    executor: Annotated[
        str,
        typer.Option(
            metavar="local|ray",
            help="local: a process pool on this machine; ray: Ray remote tasks "
            "(pip install 'actorrl\\[ray]').",
        ),
    ] = "local",
) -> None:
    """Run a scenario's sweep into DIR's results store (skipping the runs already there),
    print its summary, write tables, figures and report.md."""
    need("matplotlib", "plot", "actorrl run (its figures)")
    from actorrl.experiments import executors, sweep
    from actorrl.experiments import report as report_
    from actorrl.experiments import store as store_

    _positive("--jobs", jobs)
    if executor not in executors.EXECUTORS:
        fail(f"--executor must be one of {', '.join(executors.EXECUTORS)}, got {executor!r}")
    spec = _load_scenario(scenario, out=out, seeds=seeds, horizon=horizon)
    out_dir = Path(spec.out_dir)
    flag = "--out" if out is not None else f"{scenario}: output.dir"
    if out_dir.exists() and not out_dir.is_dir():
        fail(f"output directory {out_dir} exists and is not a directory")
    if executor == "ray":
        try:
            executors.import_ray()
        except executors.ExecutorError as exc:
            fail(str(exc))
    runs = sweep.expand(spec)
    try:
        with store_.Store.create(out_dir) as store:
            store.bind(spec, runs)
            pending = store.pending(runs)
            _say_skipped(store.path, len(runs), len(runs) - len(pending))
            if pending:
                first_run_notice()
                workers = min(jobs or _cpu_count(), len(pending))
                try:
                    _execute(pending, workers, spec.name, executor, on_done=store.put,
                             plugins=spec.plugins)
                except KeyboardInterrupt:
                    done = len(runs) - len(store.pending(runs))
                    typer.echo(
                        f"interrupted: {done} of {len(runs)} runs are in {store.path}; "
                        "run the same command again to resume",
                        err=True,
                    )
                    raise typer.Exit(130) from None
        stored = report_.load_dir(out_dir)
    except store_.StoreError as exc:
        fail(str(exc))
    except OSError as exc:
        _cannot_write(flag, out_dir, exc)
    _print_summary(stored.results, spec.name)
    try:
        written = report_.write_outputs(out_dir, stored.scenario, stored.results)
    except OSError as exc:
        _cannot_write(flag, out_dir, exc)
    names = ", ".join(p.name for p in written)
    typer.echo(f"wrote {len(written)} files to {out_dir}: {names}", err=True)


def _say_skipped(path: Path, total: int, skipped: int) -> None:
    if skipped == total:
        typer.echo(f"all {total} runs are already in {path}: nothing to run", err=True)
    elif skipped:
        typer.echo(
            f"skipped {skipped} of {total} runs already in {path}; running {total - skipped}",
            err=True,
        )


# -- actorrl plot and actorrl report -------------------------------------------------------

_DIR = Annotated[
    Path, typer.Argument(metavar="DIR", help="Output directory of a sweep (with results.sqlite).")
]


@app.command("plot")
def plot(directory: _DIR) -> None:
    """Regenerate a sweep's figures (PNG and PDF) in DIR from its results store alone."""
    need("matplotlib", "plot", "actorrl plot")
    from actorrl.experiments import plots

    stored = _load_dir(directory)
    try:
        written = plots.write_figures(directory, stored.results, title=stored.title)
    except OSError as exc:
        _cannot_write("DIR", directory, exc)
    names = ", ".join(p.name for p in written)
    typer.echo(f"wrote {len(written)} files to {directory}: {names}", err=True)


@app.command("report")
def report(directory: _DIR) -> None:
    """Write DIR/report.md (summary table and figures), the tables and the figures from
    DIR's results store alone, and print the summary."""
    need("matplotlib", "plot", "actorrl report (its figures)")
    from actorrl.experiments import report as report_

    stored = _load_dir(directory)
    name = str(stored.scenario.get("name") or "")
    _print_summary(stored.results, name)
    try:
        written = report_.write_outputs(
            directory, stored.scenario, stored.results, missing=stored.missing
        )
    except OSError as exc:
        _cannot_write("DIR", directory, exc)
    names = ", ".join(p.name for p in written)
    typer.echo(f"wrote {len(written)} files to {directory}: {names}", err=True)


def _load_dir(directory: Path) -> report_.StoredSweep:
    """The sweep stored in ``directory``, with a warning if some of its runs are missing."""
    from actorrl.experiments import report as report_
    from actorrl.experiments import store as store_

    try:
        stored = report_.load_dir(directory)
    except store_.StoreError as exc:
        fail(str(exc))
    if stored.missing:
        typer.echo(
            f"warning: {stored.missing} of {stored.total} runs of the sweep are not in the "
            f"store (an interrupted sweep); the outputs cover the {len(stored.results)} "
            "finished runs",
            err=True,
        )
    return stored


# -- actorrl warmup ------------------------------------------------------------------------


@app.command("warmup")
def warmup() -> None:
    """Compile every kernel into numba's on-disk cache now, so that no later run waits
    for it (about 75 s from a cold cache; seconds when warm)."""
    from actorrl import kernel_cache

    cases = kernel_cache.cases()
    if kernel_cache.is_warm():
        typer.echo(f"the kernel cache in {kernel_cache.directory()} is already warm; "
                   "checking it", err=True)
    else:
        typer.echo(kernel_cache.notice(kernel_cache.WARMUP_SECONDS), err=True)
    count = iter(range(1, len(cases) + 1))

    def progress(name: str) -> None:
        typer.echo(f"[{next(count)}/{len(cases)}] {name}", err=True)

    seconds = kernel_cache.warmup(progress)
    typer.echo(f"kernels ready in {kernel_cache.directory()} ({seconds:.0f} s)", err=True)


# -- helpers -------------------------------------------------------------------------------


def _cpu_count() -> int:
    """CPU cores this process may use."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return os.cpu_count() or 1


def _stdout() -> Console:
    """A console for results: at least 120 columns wide when writing to a file or pipe."""
    from rich.console import Console

    console = Console()
    if not console.is_terminal:
        console.width = max(console.width, 120)
    return console


def _print_summary(results: list[SimulationResult], title: str) -> None:
    """The summary table on stdout; to a file or pipe as wide as the table needs."""
    from rich.measure import Measurement

    from actorrl.experiments import summary

    table = summary.render_table(summary.summarize(results), title=title)
    console = _stdout()
    if not console.is_terminal:
        unbounded = console.options.update_width(10_000)
        console.width = max(console.width, Measurement.get(console, unbounded, table).maximum)
    console.print(table)


def _load_scenario(
    path: Path, *, out: Path | None, seeds: int | None, horizon: float | None
) -> scenarios.Scenario:
    """The scenario at ``path`` with the command-line overrides applied."""
    from actorrl.experiments import scenario as scenarios

    _positive("--seeds", seeds)
    _positive("--horizon", horizon)
    if horizon is not None and horizon == float("inf"):
        fail("--horizon must be finite, got inf")
    try:
        return scenarios.load(path).with_overrides(seeds=seeds, horizon=horizon, out_dir=out)
    except scenarios.ScenarioError as exc:
        fail(str(exc))


def _execute(
    runs: list[RunConfig],
    jobs: int,
    name: str,
    executor: str = "local",
    on_done: Callable[[RunConfig, SimulationResult], object] | None = None,
    plugins: tuple[str, ...] = (),
) -> list[SimulationResult]:
    """Run everything on ``executor`` (each worker loading the learner ``plugins``) with a
    progress bar on stderr; ``on_done(config, result)`` as each run finishes (the bar
    advances after it; what it returns is ignored)."""
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    from actorrl.experiments import executors, sweep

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
        where = f"{jobs} job{'s' if jobs > 1 else ''}"
        if executor != "local":
            where = f"{executor}, {where}"
        task = progress.add_task(f"{name} ({where})", total=len(runs))

        def done(config: RunConfig, result: SimulationResult) -> None:
            if on_done is not None:
                on_done(config, result)
            progress.advance(task)

        try:
            return executors.run_specs(runs, executor=executor, jobs=jobs, on_done=done,
                                       plugins=plugins)
        except sweep.RunError as exc:
            if not isinstance(exc.error, ValueError | TypeError):
                raise
            progress.stop()
            fail(str(exc))


from actorrl import cli_service  # noqa: E402,F401  (registers serve, agent and peer)
