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
from actorrl.experiments import EnvironmentSpec, RunConfig, sweep
from actorrl.experiments.curves import curves_file

REPO = Path(__file__).resolve().parents[1]
RIVERSWIM6 = REPO / "scenarios" / "riverswim6.toml"
OUTPUTS = {
    "scenario.json",
    "summary.csv",
    "runs.csv",
    curves_file(),
    "regret.png",
    "regret.pdf",
    "rounds.png",
    "rounds.pdf",
    "report.md",
    "results.sqlite",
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


def test_help_lists_run_plot_and_report() -> None:
    result = runner.invoke(app, ["--help"])
    assert result.exit_code == 0
    for command in ("run", "plot", "report", "warmup", "serve", "agent", "peer"):
        assert command in result.stdout
    result = runner.invoke(app, ["run", "--help"])
    assert result.exit_code == 0
    for flag in ("--out", "--seeds", "--horizon", "--jobs", "--executor"):
        assert flag in result.stdout
    assert "pip install 'actorrl[ray]'" in " ".join(result.stdout.replace("│", " ").split())
    for command in ("plot", "report"):
        result = runner.invoke(app, [command, "--help"])
        assert result.exit_code == 0 and "DIR" in result.stdout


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
    assert {p.name for p in out.iterdir()} == OUTPUTS | {"contributions.png", "contributions.pdf"}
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
    assert {p.name for p in out.iterdir()} == OUTPUTS | {
        "messages_bytes.png", "messages_bytes.pdf"
    }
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
        (TINY.replace("horizon = 1000", "horizon = -5"), r"run\.horizon: must be a finite number"),
        (TINY + "foo = 1\n", r"run\.foo: unknown key"),
        (TINY.replace("[run]", "[run"), r"invalid TOML: .*line 5"),
        (TINY + "latency = 2\n", r'run\.latency: engine \'reference\' .*set engine="actors"'),
        (
            TINY.replace("agents = [1, 2]", "agents = [2]") + "speeds = [1, 2]\n",
            r'run\.speeds\[1\]: engine \'reference\' .*set engine="actors"',
        ),
        (
            TINY + 'engine = "actors"\nspeeds = [1, 2]\n',
            r"run\.agents\[0\]: speeds lists 2 speeds \(one per agent\), got 1 agent;",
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
    bad = RunConfig(environment=EnvironmentSpec("riverswim"), algorithm="ucrl2", agents=2,
                    seed=0, horizon=10)
    with pytest.raises(typer.Exit) as info:
        cli._execute([bad], 1, "bad")
    assert info.value.exit_code == 2
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert last.startswith("error: run ucrl2 M=2 seed=0 failed: ")


def test_rerun_skips_finished_runs_and_more_seeds_run_only_the_new(
    tmp_path: Path, tiny: Path
) -> None:
    out = tmp_path / "out"
    store = out / "results.sqlite"
    first = runner.invoke(app, ["run", str(tiny), "--out", str(out), "--jobs", "1"])
    assert first.exit_code == 0, first.output
    assert "skipped" not in first.stderr and "nothing to run" not in first.stderr
    again = runner.invoke(app, ["run", str(tiny), "--out", str(out), "--jobs", "1"])
    assert again.exit_code == 0, again.output
    assert f"all 4 runs are already in {store}: nothing to run" in again.stderr
    assert "runs 0:" not in again.stderr  # no progress bar: nothing ran
    assert again.stdout == first.stdout
    more = runner.invoke(app, ["run", str(tiny), "--out", str(out), "--seeds", "2", "-j", "1"])
    assert more.exit_code == 0, more.output
    assert f"skipped 4 of 8 runs already in {store}; running 4" in more.stderr
    assert {r["seeds"] for r in summary_rows(out)} == {"2"}
    fewer = runner.invoke(app, ["run", str(tiny), "--out", str(out), "--seeds", "1", "-j", "1"])
    assert fewer.exit_code == 0 and "all 4 runs are already in" in fewer.stderr
    assert {r["seeds"] for r in summary_rows(out)} == {"1"}  # the seeds of this sweep


def test_another_scenario_in_the_same_dir_is_refused(tmp_path: Path, tiny: Path) -> None:
    out = tmp_path / "out"
    assert runner.invoke(app, ["run", str(tiny), "--out", str(out), "-j", "1"]).exit_code == 0
    before = (out / "summary.csv").read_text()
    result = runner.invoke(app, ["run", str(tiny), "--out", str(out), "--horizon", "500"])
    assert result.exit_code == 2
    assert result.stderr.strip() == (
        f"error: {out / 'results.sqlite'} holds the runs of scenario 'tiny' with other "
        "settings: run.horizon is 1000 there and 500 here; use another output directory "
        f"(--out), or delete {out / 'results.sqlite'} to start over"
    )
    assert result.stdout == "" and (out / "summary.csv").read_text() == before
    other = tmp_path / "other.toml"
    other.write_text(TINY.replace('kind = "riverswim"', 'kind = "gridworld"'))
    result = runner.invoke(app, ["run", str(other), "--out", str(out)])
    assert result.exit_code == 2
    assert 'environment.kind is "riverswim" there and "gridworld" here' in result.stderr


def test_plot_and_report_regenerate_from_the_store_alone(tmp_path: Path) -> None:
    scenario = tmp_path / "fleet.toml"
    scenario.write_text(FLEET.replace("latency = 1.5", "latency = [0, 1.5]"))
    out = tmp_path / "out"
    run = runner.invoke(app, ["run", str(scenario), "--out", str(out), "--jobs", "1"])
    assert run.exit_code == 0, run.output
    scenario.unlink()  # from the store alone
    kept = {"results.sqlite"}
    for path in out.iterdir():
        if path.name not in kept:
            path.unlink()
    result = runner.invoke(app, ["plot", str(out)])
    assert result.exit_code == 0, result.output
    figures = {f"{stem}.{fmt}" for stem in ("regret", "rounds", "latency", "contributions")
               for fmt in ("png", "pdf")}  # fmt: skip
    assert {p.name for p in out.iterdir()} == kept | figures
    assert result.stderr.startswith(f"wrote 8 files to {out}: regret.png, regret.pdf")
    result = runner.invoke(app, ["report", str(out)])
    assert result.exit_code == 0, result.output
    assert {p.name for p in out.iterdir()} == (
        kept | figures | {"report.md", "summary.csv", "runs.csv", curves_file(), "scenario.json"}
    )
    assert result.stdout == run.stdout  # the same summary table
    assert "latency" in result.stdout and "± " in result.stdout
    report = (out / "report.md").read_text()
    assert report.startswith("# fleet\n")
    assert "| algorithm | M | latency | speeds | seeds | T | regret/agent |" in report
    for stem in ("regret", "rounds", "latency", "contributions"):
        assert f"]({stem}.png)" in report and f"]({stem}.pdf)" in report
    assert json.loads((out / "scenario.json").read_text())["run"]["latency"] == [0.0, 1.5]


def test_plot_and_report_errors_exit_2(tmp_path: Path) -> None:
    for command in ("plot", "report"):
        result = runner.invoke(app, [command, str(tmp_path)])
        assert result.exit_code == 2
        assert result.stderr.strip() == (
            f"error: {tmp_path} has no results store (results.sqlite); run `actorrl run "
            f"SCENARIO.toml --out {tmp_path}` first"
        )
        result = runner.invoke(app, [command, str(tmp_path / "missing")])
        assert result.exit_code == 2
        assert "is not a directory with a results store" in result.stderr
        assert not (tmp_path / "missing").exists()
    (tmp_path / "results.sqlite").write_bytes(b"garbage" * 100)
    result = runner.invoke(app, ["report", str(tmp_path)])
    assert result.exit_code == 2 and "is not an actorrl results store" in result.stderr
    assert "Traceback" not in result.output
    empty = tmp_path / "empty"
    from actorrl.experiments import Store

    Store.create(empty).close()
    result = runner.invoke(app, ["plot", str(empty)])
    assert result.exit_code == 2 and "has no scenario yet" in result.stderr


def test_an_interrupted_sweep_is_reported_by_plot_and_report(tmp_path: Path, tiny: Path) -> None:
    from actorrl.experiments import Store, expand, load

    out = tmp_path / "out"
    scenario = load(tiny).with_overrides(out_dir=out)
    specs = expand(scenario)
    with Store.create(out) as store:  # what a sweep killed after its first run leaves
        store.bind(scenario, specs)
        store.put(specs[0], sweep.execute(specs[0]))
    result = runner.invoke(app, ["report", str(out)])
    assert result.exit_code == 0, result.output
    assert result.stderr.startswith(
        "warning: 3 of 4 runs of the sweep are not in the store (an interrupted sweep); "
        "the outputs cover the 1 finished runs"
    )
    assert "**Incomplete sweep**: 3 of 4 runs" in (out / "report.md").read_text()
    resumed = runner.invoke(app, ["run", str(tiny), "--out", str(out), "--jobs", "1"])
    assert resumed.exit_code == 0 and "skipped 1 of 4 runs" in resumed.stderr
    assert "Incomplete" not in (out / "report.md").read_text()


def test_ctrl_c_keeps_the_finished_runs(
    tmp_path: Path, tiny: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from actorrl.experiments import Store, executors

    def interrupted(specs, *, executor, jobs, on_done, plugins):  # the first run, then Ctrl-C
        on_done(specs[0], sweep.execute(specs[0]))
        raise KeyboardInterrupt

    monkeypatch.setattr(executors, "run_specs", interrupted)
    out = tmp_path / "out"
    result = runner.invoke(app, ["run", str(tiny), "--out", str(out), "--jobs", "1"])
    assert result.exit_code == 130
    assert result.stderr.strip().splitlines()[-1] == (
        f"interrupted: 1 of 4 runs are in {out / 'results.sqlite'}; run the same command "
        "again to resume"
    )
    assert {p.name for p in out.iterdir()} == {"results.sqlite"}  # no outputs
    with Store.open(out) as store:
        assert len(store.keys()) == 1 and len(store.missing()) == 3


def test_executor_errors_exit_2(
    tmp_path: Path, tiny: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "out"
    result = runner.invoke(app, ["run", str(tiny), "--out", str(out), "--executor", "dask"])
    assert result.exit_code == 2
    assert result.stderr.strip() == "error: --executor must be one of local, ray, got 'dask'"
    monkeypatch.setitem(sys.modules, "ray", None)  # as if Ray were not installed
    result = runner.invoke(app, ["run", str(tiny), "--out", str(out), "--executor", "ray"])
    assert result.exit_code == 2
    assert result.stderr.strip() == (
        "error: the ray executor needs Ray, which is not installed: pip install 'actorrl[ray]'"
    )
    assert not out.exists()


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


@pytest.mark.parametrize(("peers", "message"), [
    ("", "names no neighbour"),
    ("0=127.0.0.1:9001", "must name other peers"),
    ("5=127.0.0.1:9001", "must name other peers"),
    ("1=nowhere", "wants HOST:PORT"),
])
def test_peer_argument_errors_exit_2(tmp_path: Path, peers: str, message: str) -> None:
    path = tmp_path / "peers.toml"
    path.write_text(TINY.replace('["dist-ucrl", "mod-ucrl2"]', '["dist-ucrl"]')
                    .replace("[1, 2]", "[3]"))
    result = runner.invoke(app, ["peer", "-s", str(path), "--id", "0", "--listen",
                                 "127.0.0.1:9000", "--peers", peers, "--token", "t"])
    assert result.exit_code == 2, result.output
    assert message in result.output


@pytest.mark.parametrize("where", ["missing/dir/state.db", "a-directory", "not-a-database"])
def test_serve_with_an_unusable_state_file_is_one_clear_error(tmp_path: Path, tiny: Path,
                                                              where: str) -> None:
    (tmp_path / "a-directory").mkdir()
    (tmp_path / "not-a-database").write_text("plain text, not SQLite\n" * 100)
    result = runner.invoke(app, ["serve", "-s", str(tiny), "--token", "t", "--port", "0",
                                 "--state", str(tmp_path / where)])
    assert result.exit_code == cli.USAGE_ERROR
    assert result.exception is None or isinstance(result.exception, SystemExit)
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: --state ")
    assert "Traceback" not in result.output


# -- every bad input is one line ------------------------------------------------------------


def closed_port() -> int:
    import socket

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


BAD_INPUTS = [
    (["run", "{tmp}/missing.toml"], "cannot read scenario file"),
    (["run", "{tmp}"], "cannot read scenario file"),
    (["run", "{tiny}", "--seeds", "abc"], "Invalid value for '--seeds'"),
    (["run", "{tiny}", "--seeds", "-2"], "--seeds must be >= 1"),
    (["run", "{tiny}", "--horizon", "inf"], "--horizon must be finite"),
    (["run", "{tiny}", "--horizon", "nan"], "--horizon must be >= 1, got nan"),
    (["run", "{tiny}", "--jobs", "two"], "Invalid value for '--jobs'"),
    (["run", "{tiny}", "--executor", "dask"], "--executor must be one of local, ray"),
    (["run", "{tiny}", "--frobnicate"], "No such option: --frobnicate"),
    (["run"], "Missing argument 'SCENARIO.toml'"),
    (["run", "{tiny}", "--out", "{tmp}/a-file/out"], "cannot write there"),
    (["run", "{tiny}", "--out", "/proc/actorrl-out"], "--out /proc/actorrl-out: cannot write"),
    (["frobnicate"], "No such command 'frobnicate'"),
    (["plot", "{tmp}/missing"], "is not a directory with a results store"),
    (["report", "{tmp}"], "has no results store"),
    (["serve", "-s", "{tmp}/missing.toml", "--token", "t"], "cannot read scenario file"),
    (["serve", "-s", "{tiny}", "--token", "t", "--port", "70000"], "--port must be in 0..65535"),
    (["serve", "-s", "{tiny}", "--token", "t", "--port", "http"], "Invalid value for '--port'"),
    (["serve", "-s", "{tiny}", "--token", "t", "--agent-timeout", "0"], "--agent-timeout"),
    (["serve", "-s", "{tiny}", "--token", "t", "--agents", "7"], "no run of"),
    (["serve", "-s", "{tiny}", "--token", "t", "--port", "0", "--host", "256.0.0.1"],
     "cannot listen on 256.0.0.1:0"),
    (["agent", "--url", "ftp://127.0.0.1:8750", "--token", "t"], "--url wants http://HOST:PORT"),
    (["agent", "--url", "127.0.0.1:99999", "--token", "t"], "--url wants http://HOST:PORT"),
    (["agent", "--url", "http://", "--token", "t"], "--url wants http://HOST:PORT"),
    (["agent", "--url", "127.0.0.1:8750"], "a bearer token is required"),
    (["agent", "--url", "127.0.0.1:8750", "--token", "t", "--seconds-per-step", "nan"],
     "--seconds-per-step and --retries must be >= 0"),
    (["agent", "--url", "127.0.0.1:8750", "--token", "t", "--retries", "-1"],
     "--seconds-per-step and --retries must be >= 0"),
    (["agent", "--url", "127.0.0.1:{port}", "--token", "t", "--retries", "0"],
     "the coordinator at http://127.0.0.1:{port} is gone"),  # accepted without http://
    (["peer", "-s", "{tiny}", "--id", "0", "--listen", "nowhere", "--peers", "1=h:1",
      "--token", "t"], "--listen wants HOST:PORT"),
]


@pytest.mark.parametrize(("args", "message"), BAD_INPUTS,
                         ids=[" ".join(a)[:60] for a, _ in BAD_INPUTS])
def test_every_bad_input_is_one_line_and_a_nonzero_exit(
    tmp_path: Path, tiny: Path, args: list[str], message: str
) -> None:
    (tmp_path / "a-file").write_text("")
    port = closed_port()
    fill = {"tmp": str(tmp_path), "tiny": str(tiny), "port": str(port)}
    result = runner.invoke(app, [a.format(**fill) for a in args])
    assert result.exit_code != 0
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("error: ") and message.format(**fill) in lines[0], lines[0]
    assert "Traceback" not in result.output and result.stdout == ""


def test_no_arguments_prints_the_help() -> None:
    result = runner.invoke(app, [])
    assert result.exit_code == 2 and "Commands" in result.stdout


def test_a_url_without_scheme_gets_http() -> None:
    from actorrl.cli_service import coordinator_url

    assert coordinator_url("127.0.0.1:8750") == "http://127.0.0.1:8750"
    assert coordinator_url(" https://example.org:8443/ ") == "https://example.org:8443"
    assert coordinator_url("localhost") == "http://localhost"


def test_an_unwritable_output_directory_is_refused_before_anything_runs(
    tmp_path: Path, tiny: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from actorrl.experiments import executors

    def never(*args: object, **kwargs: object) -> None:
        raise AssertionError("nothing may run")

    monkeypatch.setattr(executors, "run_specs", never)
    (tmp_path / "a-file").write_text("")
    result = runner.invoke(app, ["run", str(tiny), "--out", str(tmp_path / "a-file" / "x")])
    assert result.exit_code == 2 and "cannot write there" in result.stderr


# -- the first-run notice and actorrl warmup ------------------------------------------------


def test_a_cold_cache_prints_the_first_run_notice(
    tmp_path: Path, tiny: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from actorrl import kernel_cache

    out = tmp_path / "out"
    monkeypatch.setattr(kernel_cache, "is_cold", lambda: True)
    result = runner.invoke(app, ["run", str(tiny), "--out", str(out), "-j", "1"])
    assert result.exit_code == 0, result.output
    assert result.stderr.startswith("compiling kernels, first run only, ~")
    monkeypatch.setattr(kernel_cache, "is_cold", lambda: False)
    result = runner.invoke(app, ["run", str(tiny), "--out", str(tmp_path / "again"), "-j", "1"])
    assert result.exit_code == 0 and "compiling kernels" not in result.stderr


def test_warmup_marks_the_cache_warm(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from actorrl import _numba_cache, kernel_cache

    monkeypatch.setattr(_numba_cache, "directory", lambda: tmp_path)  # an empty cache
    monkeypatch.setattr(kernel_cache, "cases", lambda: [("reference paper", {"agents": 2})])
    assert kernel_cache.is_cold() and not kernel_cache.is_warm()
    result = runner.invoke(app, ["warmup"])
    assert result.exit_code == 0, result.output
    assert result.stderr.splitlines()[:2] == [
        kernel_cache.notice(kernel_cache.WARMUP_SECONDS), "[1/1] reference paper"]
    assert f"kernels ready in {tmp_path}" in result.stderr
    assert kernel_cache.is_warm() and not kernel_cache.is_cold()
    again = runner.invoke(app, ["warmup"])
    assert again.exit_code == 0 and "already warm" in again.stderr


def test_the_warmup_cases_cover_every_learner_engine_and_algorithm() -> None:
    import actorrl
    from actorrl import kernel_cache

    cases = dict(kernel_cache.cases())
    for learner in actorrl.learn.names():
        for engine in ("reference", "actors", "gossip"):
            assert f"{engine} {learner}" in cases
    assert {c.get("algorithm", "dist-ucrl") for c in cases.values()} == set(actorrl.ALGORITHMS)
    for options in cases.values():  # every case is a valid run
        actorrl.simulate(actorrl.envs.riverswim(), horizon=1, **options)


# -- actorrl --help is fast: the heavy libraries load only in the commands that need them -----

HEAVY = ("numpy", "numba", "matplotlib", "aiohttp", "msgspec", "scipy")


def test_help_imports_none_of_the_heavy_libraries() -> None:
    code = (
        "import sys\n"
        "from actorrl.cli import app\n"
        "try:\n    app(['--help'], prog_name='actorrl')\nexcept SystemExit:\n    pass\n"
        "try:\n    app(['run', '--help'], prog_name='actorrl')\nexcept SystemExit:\n    pass\n"
        f"print(sorted({{m.split('.')[0] for m in sys.modules}} & {set(HEAVY)!r}))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60, check=True, cwd=REPO)
    assert proc.stdout.strip().splitlines()[-1] == "[]"
