"""Set-up and everyday tasks, with nothing but Python 3.11+ installed.

    python3 dev.py run    # the main job: a paper scenario, a summary and figures in results/
    python3 dev.py test   # ruff, mypy and the test suite
    python3 dev.py bench  # the benchmarks

The first call creates ``.venv`` and installs the project (editable) with the extras its
task needs: ``run`` the command line and figures (``cli,plot``), ``test`` and ``bench`` the
test extra (everything but Ray). Later calls reinstall only when ``pyproject.toml`` changed
or the task needs an extra not installed yet. Extra arguments go to the underlying tool.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parent
VENV = ROOT / ".venv"
BIN = VENV / ("Scripts" if os.name == "nt" else "bin")
PYTHON = BIN / ("python.exe" if os.name == "nt" else "python")
STAMP = VENV / ".installed"

EXTRAS = {"run": ("cli", "plot"), "test": ("test",), "bench": ("test",)}
"""The extras each task installs (``test`` includes ``cli``, ``http``, ``plot`` and
``gymnasium``; Ray only comes with ``.[ray]`` or ``.[all]``)."""
COVERS = {"test": {"cli", "http", "plot", "gymnasium"}}

TASKS = {
    "run": [[str(BIN / "actorrl"), "run", "scenarios/paper-riverswim6.toml", "--out",
             "results/paper-riverswim6"]],
    "test": [[str(PYTHON), "-m", "ruff", "check", "actorrl", "tests", "benchmarks", "dev.py"],
             [str(PYTHON), "-m", "mypy"],
             # one worker per core, at most four (the suite takes ~9 min on two, 13 on one)
             [str(PYTHON), "-m", "pytest", "-n", "auto", "--maxprocesses", "4"]],
    "bench": [[str(PYTHON), "benchmarks/bench_reference.py"]],
}


def installed_extras(digest: str) -> set[str]:
    """The extras the stamp says were installed from this ``pyproject.toml`` digest."""
    try:
        stamp = json.loads(STAMP.read_text())
    except (OSError, ValueError):
        return set()
    if not isinstance(stamp, dict) or stamp.get("pyproject") != digest:
        return set()
    return set(stamp.get("extras", ()))


def ensure_environment(task: str) -> None:
    """Create ``.venv`` and install the project with ``task``'s extras (and those already
    installed) if ``pyproject.toml`` changed or one of them is missing."""
    if sys.version_info < (3, 11):  # noqa: UP036 (dev.py may run on an older Python)
        sys.exit(f"actorrl needs Python 3.11 or newer; this is {sys.version.split()[0]}")
    digest = hashlib.sha256((ROOT / "pyproject.toml").read_bytes()).hexdigest()
    have = installed_extras(digest)
    covered = have.union(*(COVERS.get(extra, set()) for extra in have))
    if set(EXTRAS[task]) <= covered:
        return
    if not PYTHON.exists():
        print("creating .venv ...", flush=True)
        venv.create(VENV, with_pip=True)
    extras = ",".join(sorted(have | set(EXTRAS[task])))
    print(f"installing actorrl[{extras}] into .venv ...", flush=True)
    pip = [str(PYTHON), "-m", "pip", "install", "--quiet", "--disable-pip-version-check"]
    subprocess.run([*pip, "--upgrade", "pip"], check=True)
    subprocess.run([*pip, "-e", f"{ROOT}[{extras}]"], check=True)
    STAMP.write_text(json.dumps({"pyproject": digest, "extras": sorted(have | set(EXTRAS[task]))}))


def main(argv: list[str]) -> int:
    if not argv or argv[0] not in TASKS:
        print(__doc__)
        return 2
    ensure_environment(argv[0])
    commands = TASKS[argv[0]]
    for i, command in enumerate(commands):
        extra = argv[1:] if i == len(commands) - 1 else []
        code = subprocess.run([*command, *extra], cwd=ROOT).returncode
        if code:
            return code
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
