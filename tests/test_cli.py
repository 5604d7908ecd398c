"""The ``actorrl`` command line, through typer's CliRunner and as a real console script."""

from __future__ import annotations

import csv
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner

from actorrl import cli
from actorrl.cli import app
from actorrl.experiments import EnvironmentSpec, RunSpec

REPO = Path(__file__).resolve().parents[1]
RIVERSWIM6 = REPO / "scenarios" / "riverswim6.toml"
OUTPUTS = {
    "scenario.json",
    "summary.csv",
    "runs.csv",
    "regret.png",
    "regret.pdf",
    "rounds.png",
    "rounds.pdf",
}

TINY = """
name = "tiny"
[environment]
kind = "riverswim"
[run]
algorithms = ["dist-ucrl", "mod-ucrl2"]
agents = [1, 2]
seeds = 1
horizon = 1000
"""

runner = CliRunner(env={"COLUMNS": "200"})


@pytest.fixture
def tiny(tmp_path: Path) -> Path:
    path = tmp_path / "tiny.toml"
    path.write_text(TINY)
    return path


def summary_rows(out: Path) -> list[dict[str, str]]:
    with (out / "summary.csv").open() as handle:
        return list(csv.DictReader(handle))


def test_help_lists_run() -> None:
    result = runner.invoke(app, ["--help"])
    assert result.exit_code == 0
    assert "run" in result.stdout
    result = runner.invoke(app, ["run", "--help"])
    assert result.exit_code == 0
    for flag in ("--out", "--seeds", "--horizon", "--jobs"):
        assert flag in result.stdout


def test_run_writes_summary_and_figures(tmp_path: Path, tiny: Path) -> None:
    out = tmp_path / "out"
    result = runner.invoke(app, ["run", str(tiny), "--out", str(out), "--jobs", "1"])
    assert result.exit_code == 0, result.output
    assert {p.name for p in out.iterdir()} == OUTPUTS
    for name in ("regret.png", "rounds.png"):
        assert (out / name).stat().st_size > 1000
    rows = summary_rows(out)
    assert [(r["algorithm"], r["agents"], r["seeds"]) for r in rows] == [
        ("dist-ucrl", "1", "1"),
        ("dist-ucrl", "2", "1"),
        ("mod-ucrl2", "1", "1"),
        ("mod-ucrl2", "2", "1"),
    ]
    assert result.stdout.count("dist-ucrl") == 2 and result.stdout.count("mod-ucrl2") == 2
    assert "n/a" in result.stdout  # one seed: no confidence interval
    assert f"files to {out}: scenario.json, summary.csv" in result.stderr


FLEET = """
name = "fleet"
[environment]
kind = "riverswim"
[run]
algorithms = ["dist-ucrl"]
agents = [3]
seeds = 2
horizon = 3000
engine = "actors"
latency = 1.5
[run.speeds]
model = "lognormal"
values = [1.0, 0.5, 2.0]
"""


def test_run_an_actors_scenario_with_speeds_and_latency(tmp_path: Path) -> None:
    path = tmp_path / "fleet.toml"
    path.write_text(FLEET)
    out = tmp_path / "out"
    result = runner.invoke(app, ["run", str(path), "--out", str(out), "--jobs", "1"])
    assert result.exit_code == 0, result.output
    assert {p.name for p in out.iterdir()} == OUTPUTS
    rows = summary_rows(out)
    assert [(r["algorithm"], r["agents"], r["engine"], r["seeds"]) for r in rows] == [
        ("dist-ucrl", "3", "actors", "2"),
    ]
    assert all(r["regret_ci95"] and float(r["horizon"]) == 3000.0 for r in rows)
    assert result.stdout.count("dist-ucrl") == 1 and "±" in result.stdout
    saved = json.loads((out / "scenario.json").read_text())["run"]
    assert saved["speeds"] == {"model": "lognormal", "sigma": 0.5, "values": [1.0, 0.5, 2.0]}
    assert (saved["engine"], saved["latency"], saved["trigger"]) == ("actors", 1.5, "paper")


GOSSIP = """
name = "gossip"
[environment]
kind = "riverswim"
[run]
algorithms = ["dist-ucrl"]
agents = [4]
seeds = 2
horizon = 1000
engine = "actors"
mode = "gossip"
topology = ["ring", "grid", [[0, 1], [0, 2], [0, 3]]]
latency = 0.5
[run.faults]
loss = 0.05
jitter = 0.2
seed = 3
"""


def test_run_a_gossip_scenario_over_several_topologies(tmp_path: Path) -> None:
    path = tmp_path / "gossip.toml"
    path.write_text(GOSSIP)
    out = tmp_path / "out"
    result = runner.invoke(app, ["run", str(path), "--out", str(out), "--jobs", "1"])
    assert result.exit_code == 0, result.output
    assert {p.name for p in out.iterdir()} == OUTPUTS
    rows = summary_rows(out)
    assert [(r["mode"], r["topology"], r["broadcast"], r["seeds"]) for r in rows] == [
        ("gossip", "ring", "flood", "2"),
        ("gossip", "grid 2x2", "flood", "2"),
        ("gossip", "edges 0-1 0-2 0-3", "flood", "2"),
    ]
    assert all(float(r["messages_per_round_mean"]) > 0 for r in rows)
    assert all(float(r["round_latency_mean"]) > 0 for r in rows)
    with (out / "runs.csv").open() as handle:
        runs = list(csv.DictReader(handle))
    assert len(runs) == 6 and {r["policies_agree"] for r in runs} == {"True"}
    for column in ("network", "msgs/round", "grid 2x2", "edges"):
        assert column in result.stdout
    assert result.stdout.count(" ring ") == 1
    saved = json.loads((out / "scenario.json").read_text())["run"]
    assert saved["mode"] == "gossip" and saved["topology"][2] == [[0, 1], [0, 2], [0, 3]]
    assert saved["faults"]["loss"] == 0.05 and saved["faults"]["crashes"] == []


def test_flags_override_the_file(tmp_path: Path) -> None:
    out = tmp_path / "rs6"
    args = ["run", str(RIVERSWIM6), "--out", str(out), "--seeds", "2", "--horizon", "2000"]
    result = runner.invoke(app, [*args, "--jobs", "1"])
    assert result.exit_code == 0, result.output
    rows = summary_rows(out)
    assert [(r["algorithm"], r["agents"]) for r in rows] == [
        (algorithm, m) for algorithm in ("dist-ucrl", "mod-ucrl2") for m in ("1", "4", "16")
    ]
    assert {r["seeds"] for r in rows} == {"2"}
    assert {float(r["horizon"]) for r in rows} == {2000.0}
    assert all(r["regret_ci95"] for r in rows)
    assert "±" in result.stdout


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--seeds", "0"], "error: --seeds must be >= 1, got 0"),
        (["--horizon", "-5"], "error: --horizon must be >= 1, got -5"),
        (["--jobs", "0"], "error: --jobs must be >= 1, got 0"),
    ],
)
def test_bad_flags_exit_2_and_write_nothing(
    tmp_path: Path, tiny: Path, extra: list[str], message: str
) -> None:
    out = tmp_path / "out"
    result = runner.invoke(app, ["run", str(tiny), "--out", str(out), *extra])
    assert result.exit_code == 2
    assert result.stderr.strip() == message
    assert result.stdout == ""
    assert not out.exists()


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (TINY.replace('"mod-ucrl2"', '"mod_ucrl2"'), r"run\.algorithms\[1\]: unknown algorithm"),
        (TINY.replace("horizon = 1000", "horizon = -5"), r"run\.horizon: must be a number >= 1"),
        (TINY + "foo = 1\n", r"run\.foo: unknown key"),
        (TINY.replace("[run]", "[run"), r"invalid TOML: .*line 5"),
        (TINY + "latency = 2\n", r'run\.latency: engine \'reference\' .*set engine = "actors"'),
        (
            TINY.replace("agents = [1, 2]", "agents = [2]") + "speeds = [1, 2]\n",
            r'run\.speeds\[1\]: engine \'reference\' .*set engine = "actors"',
        ),
        (
            TINY + 'engine = "actors"\nspeeds = [1, 2]\n',
            r"run\.agents\[0\]: run\.speeds lists 2 speeds \(one per agent\), got 1 agent;",
        ),
        (
            TINY + 'engine = "actors"\ntrigger = "speed-aware"\n',
            r"run\.trigger: trigger 'speed-aware' is a variant of 'dist-ucrl'",
        ),
        (TINY + 'mode = "gossip"\n', r"run\.engine: mode 'gossip' runs on the asyncio actor"),
        (
            TINY + 'engine = "actors"\nmode = "gossip"\n',
            r"run\.algorithms\[1\]: mode 'gossip' runs dist-UCRL, got 'mod-ucrl2'",
        ),
        (TINY + 'topology = "ring"\n', r"run\.topology: only used by mode 'gossip'"),
        (
            GOSSIP.replace("[[0, 1], [0, 2], [0, 3]]", "[[0, 1], [2, 3]]"),
            r"run\.topology\[2\]: with 4 agents: topology 'edges' is not connected: its "
            r"components are \[0, 1\]; \[2, 3\]",
        ),
        (
            GOSSIP + "crashes = [[0, 10]]\n",
            r"run\.faults\.crashes: on the edge list with 4 agents the peers left after the "
            r"crashes \[0\] would not be connected",
        ),
    ],
)
def test_bad_scenario_exits_2_with_one_line(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    out = tmp_path / "out"
    result = runner.invoke(app, ["run", str(path), "--out", str(out)])
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {path}: ")
    assert re.search(message, lines[0])
    assert "Traceback" not in result.output
    assert not out.exists()


def test_unreadable_scenario_and_bad_output(tmp_path: Path, tiny: Path) -> None:
    result = runner.invoke(app, ["run", str(tmp_path / "missing.toml")])
    assert result.exit_code == 2
    assert "missing.toml: cannot read scenario file" in result.stderr
    blocker = tmp_path / "file"
    blocker.write_text("")
    result = runner.invoke(app, ["run", str(tiny), "--out", str(blocker)])
    assert result.exit_code == 2
    assert "is not a directory" in result.stderr


def test_a_run_rejecting_its_arguments_is_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    bad = RunSpec(EnvironmentSpec("riverswim"), algorithm="ucrl2", agents=2, seed=0, horizon=10)
    with pytest.raises(typer.Exit) as info:
        cli._execute([bad], 1, "bad")
    assert info.value.exit_code == 2
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert last.startswith("error: run ucrl2 M=2 seed=0 failed: ")


def console_script() -> str:
    script = Path(sys.executable).with_name("actorrl")
    found = str(script) if script.exists() else shutil.which("actorrl")
    if found is None:
        pytest.skip("the actorrl console script is not installed")
    return found


def test_console_script_runs_a_sweep_in_a_process_pool(tmp_path: Path, tiny: Path) -> None:
    out = tmp_path / "out"
    args = [console_script(), "run", str(tiny), "--out", str(out), "--seeds", "2", "--jobs", "2"]
    proc = subprocess.run(args, capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr
    assert {p.name for p in out.iterdir()} == OUTPUTS
    assert {r["seeds"] for r in summary_rows(out)} == {"2"}
    assert "mod-ucrl2" in proc.stdout


def test_console_script_error_is_one_line(tmp_path: Path) -> None:
    args = [console_script(), "run", str(tmp_path / "missing.toml")]
    proc = subprocess.run(args, capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("error: ")
    assert proc.stdout == ""
