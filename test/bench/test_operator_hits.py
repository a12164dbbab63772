"""bench/operator_hits.py counts each operator's passes without changing what the search finds."""
from __future__ import annotations

from bench_scripts import load

import coroute_ros.heuristics.search.engine as engine
from coroute_ros.heuristics.polish import polish
from coroute_ros.planners.greedy_construct import plan_greedy_construct
from coroute_ros.problem.generator import generate


def test_counted_passes_leave_the_polish_plan_as_it_is(monkeypatch):
    hits = load("operator_hits")
    inst = generate(12, 4, 2, 1, seed=3)
    start = plan_greedy_construct(inst)
    plain = polish(inst, start, float("inf"), seed=0, rounds=1)
    counter = hits.PassCounter()
    monkeypatch.setattr(engine, "run", counter)
    counted = polish(inst, start, float("inf"), seed=0, rounds=1)
    assert (counted.uavs, counted.ugvs) == (plain.uavs, plain.ugvs)
    got = counter.take()
    assert got["Relocate"]["improving"] >= 1  # greedy-construct's plan is not a local optimum here
    assert all(0 <= g["improving"] <= g["passes"] for g in got.values())
    assert counter.take() == {}  # taking the counts clears them


def test_the_summary_sums_improving_passes_per_operator():
    hits = load("operator_hits")
    rows = [{"config": "c", "method": "m", "operators": {"Merge": {"improving": 1, "passes": 4, "seconds": 0.1}}},
            {"config": "c", "method": "m", "operators": {"Merge": {"improving": 2, "passes": 5, "seconds": 0.1},
                                                        "TwoOpt": {"improving": 0, "passes": 3, "seconds": 0.0}}}]
    table = hits.summary(rows)
    assert "| Merge | 3 / 9 | 3 |" in table
    assert "| TwoOpt | 0 / 3 | 0 |" in table
    assert hits.parse_config("U45G15-4-2") == (45, 15, 4, 2)
