"""Every scenario shipped in scenarios/ is valid and names the settings it promises."""

from __future__ import annotations

from pathlib import Path

import pytest

from actorrl.experiments import scenario

SCENARIOS = sorted((Path(__file__).parents[1] / "scenarios").glob("*.toml"))


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_shipped_scenarios_load(path):
    loaded = scenario.load(path)
    assert loaded.name == path.stem


@pytest.mark.parametrize("name", ["paper-riverswim6", "paper-riverswim12", "paper-gridworld"])
def test_paper_scenarios_match_section_7(name):
    run = scenario.load(Path(__file__).parents[1] / "scenarios" / f"{name}.toml").run
    assert set(run.algorithms) == {"dist-ucrl", "mod-ucrl2"}
    assert set(run.agents) >= {1, 2, 4, 8, 16}
    assert run.seeds == 50 and run.horizon == 100_000
