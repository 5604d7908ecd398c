"""Confidence intervals and summary rows."""

from __future__ import annotations

import dataclasses
import itertools
import math

import msgspec
import numpy as np
import pytest

from actorrl import durations
from actorrl.experiments.summary import (
    config_label,
    config_of,
    mean_ci,
    render_table,
    run_record,
    speeds_label,
    summarize,
    t_quantile_975,
    varying_fields,
)
from actorrl.result import SimulationResult


def test_mean_ci_hand_computed() -> None:
    # values 1, 2, 3, 4: mean 2.5, sample variance 5/3, s = 1.290994, s/sqrt(4) = 0.645497;
    # t_{0.975, 3} = 3.1824, so the half-width is 3.1824 * 0.645497 = 2.054230.
    mean, half = mean_ci([1.0, 2.0, 3.0, 4.0])
    assert mean == 2.5
    assert half == pytest.approx(2.054230, abs=1e-5)


def test_mean_ci_two_values() -> None:
    # values 10, 14: s = 2*sqrt(2), s/sqrt(2) = 2, t_{0.975, 1} = 12.7062 -> 25.4124.
    assert mean_ci([10, 14]) == (12.0, pytest.approx(25.4124))


def test_mean_ci_single_value_has_no_interval() -> None:
    assert mean_ci([7.5]) == (7.5, None)
    with pytest.raises(ValueError, match="at least one"):
        mean_ci([])


def test_t_quantile_matches_scipy() -> None:
    stats = pytest.importorskip("scipy.stats")
    for df in [1, 2, 3, 5, 10, 29, 30, 31, 45, 100, 10_000]:
        assert t_quantile_975(df) == pytest.approx(stats.t.ppf(0.975, df), abs=1e-4)
    for df in [31, 50, 200]:
        assert t_quantile_975(df) == pytest.approx(stats.t.ppf(0.975, df), abs=1e-7)


def test_t_quantile_decreases_to_normal() -> None:
    values = [t_quantile_975(df) for df in range(1, 200)]
    assert all(a > b for a, b in itertools.pairwise(values))
    assert values[-1] > 1.959963984540054 > values[-1] - 0.02
    with pytest.raises(ValueError):
        t_quantile_975(0)


def fake_result(algorithm: str, agents: int, seed: int, final: float) -> SimulationResult:
    """A hand-made result (for the pure summary functions; engines are tested elsewhere)."""
    checkpoints = np.array([0.0, 50.0, 100.0])
    regret = np.tile(np.array([0.0, final / 2, final]), (agents, 1))
    return SimulationResult(
        algorithm=algorithm,
        engine="reference",
        mode="central",
        agents=agents,
        horizon=100,
        seed=seed,
        n_states=6,
        n_actions=2,
        optimal_gain=0.4,
        checkpoints=checkpoints,
        regret=regret,
        pseudo_regret=regret * 0.5,
        sync_times=np.arange(3 + seed, dtype=float),
        sync_samples=np.arange(3 + seed),
        policies=np.zeros((3 + seed, 6), dtype=np.int64),
        steps=np.full(agents, 100),
        triggers=np.ones(agents, dtype=np.int64),
        evi_iterations=np.ones(3 + seed, dtype=np.int64),
        messages={"sync": 10 * agents, "counts": 2},
    )


def test_summarize_groups_by_configuration_in_order() -> None:
    results = [
        fake_result("dist-ucrl", 4, 0, 10.0),
        fake_result("mod-ucrl2", 4, 0, 6.0),
        fake_result("dist-ucrl", 4, 1, 14.0),
        fake_result("dist-ucrl", 1, 0, 20.0),
    ]
    rows = summarize(results)
    assert [(r.algorithm, r.agents, r.seeds) for r in rows] == [
        ("dist-ucrl", 4, 2),
        ("mod-ucrl2", 4, 1),
        ("dist-ucrl", 1, 1),
    ]
    first = rows[0]
    assert first.regret_mean == 12.0
    assert first.regret_ci95 == pytest.approx(25.4124)
    assert first.pseudo_regret_mean == 6.0
    assert first.sync_rounds_mean == 3.5 and first.sync_rounds_max == 4
    assert first.theorem2_bound == pytest.approx(1 + 2 * 48 + 48 * math.log2(400))
    assert first.messages_mean == 42.0
    assert rows[1].regret_ci95 is None and rows[1].theorem2_bound is None


def test_render_table_shows_na_for_a_single_seed() -> None:
    from rich.console import Console

    rows = summarize([fake_result("mod-ucrl2", 1, 0, 6.0), fake_result("dist-ucrl", 2, 0, 1.0)])
    console = Console(width=200, record=True)
    console.print(render_table(rows))
    text = console.export_text()
    assert "n/a" in text and "mod-ucrl2" in text and "100" in text


def test_run_record_has_final_values() -> None:
    record = run_record(fake_result("dist-ucrl", 2, 1, 8.0))
    assert record["regret"] == 8.0
    assert record["sync_rounds"] == 4
    assert record["messages"] == 22
    assert record["steps"] == 200


def fake_gossip(topology: str, broadcast: str, seed: int, final: float) -> SimulationResult:
    result = fake_result("dist-ucrl", 4, seed, final)
    details = {"topology": topology, "broadcast": broadcast,
               "round_latency": np.array([1.0, 3.0]), "policies_agree": True, "failures": []}
    return dataclasses.replace(result, engine="actors", mode="gossip", details=details,
                               bytes={"counts": 500})


def test_gossip_rows_are_grouped_by_topology_and_broadcast() -> None:
    results = [
        fake_gossip("ring", "flood", 0, 10.0),
        fake_gossip("grid 2x2", "flood", 0, 12.0),
        fake_gossip("ring", "spanning-tree", 0, 14.0),
        fake_gossip("ring", "flood", 1, 20.0),
        fake_result("dist-ucrl", 4, 0, 30.0),
    ]
    rows = summarize(results)
    assert [(r.mode, r.topology, r.broadcast, r.seeds) for r in rows] == [
        ("gossip", "ring", "flood", 2),
        ("gossip", "grid 2x2", "flood", 1),
        ("gossip", "ring", "spanning-tree", 1),
        ("central", None, None, 1),
    ]
    ring = rows[0]
    assert ring.regret_mean == 15.0
    # 42 messages and 500 bytes over 2 (seed 0) and 3 (seed 1) rounds after the first
    assert ring.messages_per_round_mean == pytest.approx((42 / 2 + 42 / 3) / 2)
    assert ring.bytes_per_round_mean == pytest.approx((500 / 2 + 500 / 3) / 2)
    assert ring.round_latency_mean == 2.0
    assert rows[3].round_latency_mean is None and rows[3].bytes_per_round_mean == 0.0
    record = run_record(results[0])
    assert (record["mode"], record["topology"], record["broadcast"]) == ("gossip", "ring", "flood")
    assert record["messages_per_round"] == 21.0 and record["round_latency_mean"] == 2.0
    assert (record["policies_agree"], record["failures"]) == (True, 0)


def test_a_single_round_has_no_per_round_rate() -> None:
    result = fake_result("dist-ucrl", 1, 0, 1.0)
    single = dataclasses.replace(result, sync_times=np.zeros(1), sync_samples=np.zeros(1),
                                 policies=np.zeros((1, 6), dtype=np.int64),
                                 evi_iterations=np.ones(1, dtype=np.int64))
    (row,) = summarize([single])
    assert row.messages_per_round_mean is None and row.bytes_per_round_mean is None
    assert run_record(single)["messages_per_round"] is None


def test_the_table_names_the_network_of_mixed_rows() -> None:
    from rich.console import Console

    rows = summarize([
        fake_result("dist-ucrl", 4, 0, 30.0),
        fake_gossip("ring", "flood", 0, 10.0),
        fake_gossip("ring", "spanning-tree", 0, 14.0),
    ])
    console = Console(width=120, record=True)
    console.print(render_table(rows))
    lines = console.export_text().splitlines()
    assert "network" in lines[1] and "msgs/round" in lines[1] and "regret/agent" in lines[1]
    assert [line.split()[2] for line in lines[3:6]] == ["central", "ring", "ring"]
    assert "(tree)" in "".join(lines[5:7])  # the spanning-tree row (it may wrap)
    assert lines[4].split()[-1] == "21.0"  # 42 messages over 2 rounds


def configured(result: SimulationResult, **changes: object) -> SimulationResult:
    """``result`` with its configuration changed (``latency``, ``speeds``...)."""
    return dataclasses.replace(result, config=msgspec.structs.replace(config_of(result),
                                                                      **changes))


def test_latency_speeds_and_trigger_keep_configurations_apart() -> None:
    base = fake_result("dist-ucrl", 2, 0, 10.0)
    slow = configured(base, latency=1.5)
    fleet = configured(dataclasses.replace(base, speeds=np.array([1.0, 2.0])),
                       speeds=durations.lognormal(0.5, [1.0, 2.0]))
    aware = configured(dataclasses.replace(base, trigger="speed-aware"), trigger="speed-aware")
    rows = summarize([base, slow, fleet, aware, dataclasses.replace(slow, seed=1)])
    assert [(r.latency, r.speeds, r.trigger, r.seeds) for r in rows] == [
        (0.0, None, "paper", 1),
        (1.5, None, "paper", 2),
        (0.0, "lognormal σ=0.5: 1,2", "paper", 1),
        (0.0, None, "speed-aware", 1),
    ]
    record = run_record(fleet)
    assert (record["latency"], record["speeds"], record["trigger"]) == (
        0.0, "lognormal σ=0.5: 1,2", "paper"
    )
    assert list(record)[:8] == [
        "algorithm", "agents", "seed", "horizon", "engine", "mode", "topology", "broadcast",
    ]


def test_speeds_label() -> None:
    base = fake_result("dist-ucrl", 3, 0, 1.0)
    assert speeds_label(base) is None
    assert speeds_label(dataclasses.replace(base, speeds=np.ones(3))) is None
    assert speeds_label(dataclasses.replace(base, speeds=np.array([0.5, 1, 2]))) == "0.5,1,2"
    exponential = configured(dataclasses.replace(base, speeds=np.ones(3)),
                             speeds=durations.exponential())
    assert speeds_label(exponential) == "exponential"


def test_varying_fields_and_config_labels() -> None:
    a = fake_result("dist-ucrl", 2, 0, 1.0)
    b = configured(a, latency=2.0)
    c = dataclasses.replace(fake_result("mod-ucrl2", 4, 0, 1.0), horizon=200)
    assert varying_fields([a, a]) == []
    assert varying_fields([a, b]) == ["latency"]
    assert varying_fields([a, b, c]) == ["algorithm", "M", "latency", "T"]
    assert config_label(b, ["latency"]) == "dist-ucrl, M=2, latency 2"
    assert config_label(c, ["T", "engine"], always=("M",)) == "M=4, reference, T=200"


def test_the_table_shows_latency_when_a_row_has_one() -> None:
    from rich.console import Console

    a = fake_result("dist-ucrl", 2, 0, 1.0)
    rows = summarize([a, configured(a, latency=0.5)])
    console = Console(width=200, record=True)
    console.print(render_table(rows))
    lines = console.export_text().splitlines()
    assert lines[1].split()[:3] == ["algorithm", "M", "latency"]
    assert [line.split()[2] for line in lines[3:5]] == ["0", "0.5"]
