"""Set-up and everyday tasks, with nothing but Python 3.11+ installed.

    python3 dev.py run    # the main job: a paper scenario, a summary and figures in results/
    python3 dev.py test   # ruff and the test suite
    python3 dev.py bench  # the benchmarks

The first call creates ``.venv`` and installs the project with its test extra; later calls
reinstall only when ``pyproject.toml`` changed. Extra arguments go to the underlying tool.
"""

from __future__ import annotations

import hashlib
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

TASKS = {
    "run": [[str(BIN / "actorrl"), "run", "scenarios/paper-riverswim6.toml", "--out",
             "results/paper-riverswim6"]],
    "test": [[str(PYTHON), "-m", "ruff", "check", "actorrl", "tests", "benchmarks", "dev.py"],
             [str(PYTHON), "-m", "pytest"]],
    "bench": [[str(PYTHON), "benchmarks/bench_reference.py"]],
}


def ensure_environment() -> None:
    """Create ``.venv`` and install the project if missing or out of date."""
    if sys.version_info < (3, 11):  # noqa: UP036 (dev.py may run on an older Python)
        sys.exit(f"actorrl needs Python 3.11 or newer; this is {sys.version.split()[0]}")
    digest = hashlib.sha256((ROOT / "pyproject.toml").read_bytes()).hexdigest()
    if STAMP.exists() and STAMP.read_text() == digest:
        return
    if not PYTHON.exists():
        print("creating .venv ...", flush=True)
        venv.create(VENV, with_pip=True)
    print("installing actorrl and its test extra into .venv ...", flush=True)
    pip = [str(PYTHON), "-m", "pip", "install", "--quiet", "--disable-pip-version-check"]
    subprocess.run([*pip, "--upgrade", "pip"], check=True)
    subprocess.run([*pip, "-e", f"{ROOT}[test]"], check=True)
    STAMP.write_text(digest)


def main(argv: list[str]) -> int:
    if not argv or argv[0] not in TASKS:
        print(__doc__)
        return 2
    ensure_environment()
    commands = TASKS[argv[0]]
    for i, command in enumerate(commands):
        extra = argv[1:] if i == len(commands) - 1 else []
        code = subprocess.run([*command, *extra], cwd=ROOT).returncode
        if code:
            return code
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
