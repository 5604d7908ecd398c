"""The package's metadata, license and citation agree with each other; the core install
runs without the extras; dev.py installs what each task needs."""

from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
import tomllib
from importlib import metadata
from pathlib import Path

import pytest

import actorrl

ROOT = Path(__file__).resolve().parents[1]
PROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]


def test_the_version_comes_from_the_package_metadata():
    assert actorrl.__version__ == metadata.version("actorrl") == PROJECT["version"]


def test_the_license_file_matches_the_declared_license():
    assert PROJECT["license"] == "MIT"
    assert (ROOT / "LICENSE").read_text().startswith("MIT License")


def test_the_citation_file_names_the_paper_and_this_version():
    citation = (ROOT / "CITATION.cff").read_text()
    assert re.search(r"^version: (\S+)$", citation, re.M).group(1) == PROJECT["version"]
    assert "arXiv:2102.10740" in citation and "Communication Efficient Parallel" in citation
    assert "arXiv:2102.10740" in (ROOT / "README.md").read_text()


def test_the_package_declares_its_type_hints():
    assert (Path(actorrl.__file__).parent / "py.typed").exists()
    assert "Typing :: Typed" in PROJECT["classifiers"]


# -- the core install: numpy, numba, msgspec, threadpoolctl and nothing else ---------------

OPTIONAL = ("typer", "rich", "click", "matplotlib", "aiohttp", "uvloop", "gymnasium", "scipy",
            "ray")
BLOCK = f"""
import sys

class Block:
    '''Import nothing from the optional extras, as in a core-only install.'''

    def find_spec(self, name, path=None, target=None):
        if name.partition(".")[0] in {OPTIONAL!r}:
            raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)

sys.meta_path.insert(0, Block())
"""


def without_extras(code: str) -> subprocess.CompletedProcess[str]:
    """Run ``code`` in a fresh interpreter that cannot import any optional dependency."""
    return subprocess.run([sys.executable, "-c", BLOCK + code], capture_output=True,
                          text=True, timeout=300, check=False, cwd=ROOT)


def test_the_core_install_runs_simulate_on_both_engines():
    proc = without_extras(
        "import actorrl\n"
        "mdp = actorrl.envs.riverswim()\n"
        "res = actorrl.simulate(mdp, agents=4, horizon=1000)\n"
        "act = actorrl.simulate(mdp, agents=2, horizon=200, engine='actors')\n"
        "print(res.agents, act.agents, actorrl.__version__)\n"
        f"print(sorted({{m.partition('.')[0] for m in sys.modules}} & {set(OPTIONAL)!r}))\n"
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines() == [f"4 2 {metadata.version('actorrl')}", "[]"]


def test_the_console_script_without_the_cli_extra_says_how_to_install_it():
    proc = without_extras("import runpy\nrunpy.run_module('actorrl', run_name='__main__')\n")
    assert proc.returncode == 1
    assert proc.stderr == ("error: the actorrl command line needs the 'cli' extra (typer is "
                           "not installed): pip install 'actorrl[cli]'\n")


def test_the_extras_split_the_optional_dependencies():
    def names(requirements: list[str]) -> set[str]:
        return {re.split(r"[<>=;\[ ]", r, maxsplit=1)[0] for r in requirements}

    extras = PROJECT["optional-dependencies"]
    assert names(PROJECT["dependencies"]) == {"numpy", "numba", "msgspec", "threadpoolctl"}
    assert names(extras["cli"]) == {"typer", "rich"}
    assert names(extras["http"]) == {"aiohttp", "uvloop"}
    assert names(extras["plot"]) == {"matplotlib"}
    assert extras["all"] == ["actorrl[cli,http,plot,gymnasium,ray]"]
    assert not any("ray" in r for r in extras["test"])  # Ray's tests skip without it
    assert PROJECT["scripts"]["actorrl"] == "actorrl.__main__:main"


# -- dev.py installs what each task needs, once --------------------------------------------


def load_dev():
    spec = importlib.util.spec_from_file_location("dev", ROOT / "dev.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_dev_py_installs_each_tasks_extras_once(tmp_path, monkeypatch):
    dev = load_dev()
    installs: list[str] = []

    def fake_run(command, check):
        if "-e" in command:
            installs.append(command[-1].rpartition("[")[2].rstrip("]"))

    (tmp_path / "python").write_text("")
    monkeypatch.setattr(dev, "STAMP", tmp_path / ".installed")
    monkeypatch.setattr(dev, "PYTHON", tmp_path / "python")
    monkeypatch.setattr(dev.subprocess, "run", fake_run)
    dev.ensure_environment("run")
    dev.ensure_environment("run")
    assert installs == ["cli,plot"]  # the main job: no Ray, no test tools
    dev.ensure_environment("test")
    dev.ensure_environment("run")
    dev.ensure_environment("bench")
    assert installs == ["cli,plot", "cli,plot,test"]
    (tmp_path / ".installed").write_text("0123abcd")  # an old stamp: a plain digest
    dev.ensure_environment("run")
    assert installs[-1] == "cli,plot"
    test_extra = {e for r in PROJECT["optional-dependencies"]["test"]
                  if r.startswith("actorrl[") for e in r[8:-1].split(",")}
    assert dev.COVERS["test"] == test_extra


def test_import_actorrl_is_lazy_and_the_names_resolve():
    proc = subprocess.run([sys.executable, "-c", (
        "import sys, actorrl\n"
        "print(sorted({'numpy', 'numba', 'msgspec'} & set(sys.modules)))\n"
        "import actorrl.simulate\n"
        "print(callable(actorrl.simulate), actorrl.config.RunConfig.__name__)\n"
        "print(sorted(set(actorrl.__all__) - set(dir(actorrl))))\n")],
        capture_output=True, text=True, timeout=120, check=True, cwd=ROOT)
    assert proc.stdout.splitlines() == ["[]", "True RunConfig", "[]"]


@pytest.mark.parametrize(("args", "message"), [
    (["run", "scenarios/riverswim6.toml"],
     "error: actorrl run (its figures) needs the 'plot' extra (matplotlib is not installed): "
     "pip install 'actorrl[plot]'"),
    (["agent", "--url", "127.0.0.1:8750", "--token", "t"],
     "error: actorrl agent needs the 'http' extra (aiohttp is not installed): "
     "pip install 'actorrl[http]'"),
])
def test_a_command_whose_extra_is_missing_says_which(args, message):
    code = BLOCK.replace("'typer', 'rich', 'click', ", "") + (
        f"import sys\nsys.argv = ['actorrl', *{args!r}]\n"
        "import runpy\nrunpy.run_module('actorrl', run_name='__main__')\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, check=False, cwd=ROOT)
    assert proc.returncode == 2 and proc.stderr == message + "\n", proc.stderr
