"""Regenerate the figures of docs/ from the shipped scenarios.

    .venv/bin/python docs/figures/regenerate.py                 # every figure below
    .venv/bin/python docs/figures/regenerate.py latency --jobs 2

Each scenario runs through ``actorrl run scenarios/NAME.toml --out results/NAME`` (a run
already in that directory's results store is read back, not run again), which writes its
figures; the ones the docs show are then copied here as ``NAME-STEM.png``. Nothing is
tuned: the scenarios run as shipped (seeds, horizon and all). The live fleet page
(``live-page.png``) is a browser screenshot, taken by ``tests/service/test_live.py``.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent

FIGURES: dict[str, dict[str, str]] = {
    "paper-riverswim6": {"regret": "paper-riverswim6-regret", "rounds": "paper-riverswim6-rounds"},
    "paper-riverswim12": {"regret": "paper-riverswim12-regret",
                          "rounds": "paper-riverswim12-rounds"},
    "paper-gridworld": {"regret": "paper-gridworld-regret", "rounds": "paper-gridworld-rounds"},
    "confidence-sets": {"regret-riverswim-6": "confidence-sets-riverswim6-regret",
                        "regret-grid-world": "confidence-sets-gridworld-regret"},
    "gossip-topologies": {"regret": "gossip-topologies-regret",
                          "messages_bytes": "gossip-topologies-messages-bytes"},
    "latency": {"latency": "latency-latency"},
    "heterogeneous-fleet": {"contributions": "heterogeneous-fleet-contributions"},
}  # fmt: skip
"""Scenario -> {figure file stem written by ``actorrl run`` -> name of its copy here}."""


def regenerate(name: str, results: Path, jobs: int | None) -> list[Path]:
    """Run (or resume) scenario ``name`` into ``results/name`` and copy its figures here."""
    out = results / name
    command = [str(Path(sys.executable).parent / "actorrl"), "run",
               str(REPO / "scenarios" / f"{name}.toml"), "--out", str(out)]  # fmt: skip
    if jobs is not None:
        command += ["--jobs", str(jobs)]
    subprocess.run(command, check=True, cwd=REPO)
    copied = []
    for stem, target in FIGURES[name].items():
        source = out / f"{stem}.png"
        if not source.exists():
            raise SystemExit(f"error: {name} wrote no {source.name} (in {out})")
        copied.append(Path(shutil.copyfile(source, HERE / f"{target}.png")))
    return copied


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenarios", nargs="*", metavar="NAME",
                        help=f"scenarios to regenerate (default: all of {', '.join(FIGURES)})")
    parser.add_argument("--results", type=Path, default=REPO / "results",
                        help="where the sweeps' directories go (default: results/)")
    parser.add_argument("--jobs", "-j", type=int, default=None,
                        help="worker processes (default: one per CPU core)")  # fmt: skip
    args = parser.parse_args(argv)
    unknown = [name for name in args.scenarios if name not in FIGURES]
    if unknown:
        parser.error(f"unknown scenario {unknown[0]!r}; choose from {', '.join(FIGURES)}")
    for name in args.scenarios or list(FIGURES):
        for path in regenerate(name, args.results, args.jobs):
            print(f"wrote {path.relative_to(REPO)}")


if __name__ == "__main__":
    main()
