"""Experiments: scenario files, sweeps over them, summary tables and figures."""

from actorrl.experiments.scenario import (
    ALGORITHMS,
    ENGINES,
    ENVIRONMENTS,
    EnvironmentSpec,
    RunConfig,
    Scenario,
    ScenarioError,
    load,
    loads,
)
from actorrl.experiments.summary import (
    SummaryRow,
    mean_ci,
    render_table,
    summarize,
    t_quantile_975,
)
from actorrl.experiments.sweep import RunError, RunSpec, expand, run_all, write_outputs

__all__ = [
    "ALGORITHMS",
    "ENGINES",
    "ENVIRONMENTS",
    "EnvironmentSpec",
    "RunConfig",
    "RunError",
    "RunSpec",
    "Scenario",
    "ScenarioError",
    "SummaryRow",
    "expand",
    "load",
    "loads",
    "mean_ci",
    "render_table",
    "run_all",
    "summarize",
    "t_quantile_975",
    "write_outputs",
]
