"""The pareto suite's tables (coroute_ros/bench/pareto.py) from hand-made rows."""
import pytest

from coroute_ros.bench import pareto
from coroute_ros.bench.suites import Config, get_suite


def _row(config, k, method, minutes, seconds=1.0, status="ok"):
    return {"config": config, "instance": str(k), "method": method, "status": status,
            "mission_time_min": str(minutes), "seconds": str(seconds)}


ROWS = [
    _row("small", 0, "exact", 100.0), _row("small", 1, "exact", 200.0),
    _row("small", 0, "drl:time_limit=0.5", 101.0), _row("small", 1, "drl:time_limit=0.5", 206.0),
    _row("small", 0, "drl:time_limit=1", 100.0), _row("small", 1, "drl:time_limit=1", 202.0),
    _row("small", 0, "bilevel-ts:time_limit=1", 110.0), _row("small", 1, "bilevel-ts:time_limit=1", 0, status="error"),
    _row("big", 0, "drl:time_limit=1", 300.0), _row("big", 0, "drl:time_limit=2", 310.0),
    _row("big", 0, "construct-search:time_limit=1", 290.0),
]


def test_curves_average_each_budget_and_measure_gaps_where_the_optimum_is_known():
    table = pareto.curves(ROWS)
    small = table["small"]
    assert small["reference"] and not table["big"]["reference"]
    half = small["methods"]["drl"][0.5]
    assert half["mean"] == pytest.approx(153.5) and half["gap"] == pytest.approx((1.0 + 3.0) / 2)
    assert half["worst_gap"] == pytest.approx(3.0)
    assert small["methods"]["drl"][1.0]["gap"] == pytest.approx(0.5)
    ts = small["methods"]["bilevel-ts"][1.0]
    assert ts["n"] == 1 and ts["failed"] == 1  # a failed plan is counted, never averaged in
    assert "exact" not in small["methods"]


def test_inversions_and_headline_say_where_drl_got_worse_and_where_it_is_best():
    table = pareto.curves(ROWS)
    assert pareto.inversions(table) == [("big", 1.0, 2.0)]
    head = pareto.headline(table)
    # against bilevel-ts on the one instance both planned: 100 / 110
    assert "small: drl 0.909 of bilevel-ts at 1 s, 0.50 % from the optimum; lowest of all at 1 of 1 budgets" in head
    assert "big: drl 1.034 of construct-search at 1 s; lowest of all at 0 of 1 budgets" in head
    text = pareto.markdown(table)
    assert "| drl | 153.5 (2.00 %, worst 3.0 %)" in text and "1 failed" in text


def test_the_suite_runs_every_method_at_every_budget_and_the_optimum_only_where_it_is_proven():
    suite = get_suite("pareto")
    labels = suite.methods.split(",")
    assert len(labels) == 4 * 6 and "drl:time_limit=0.25" in labels and "construct-search:time_limit=8" in labels
    assert pareto.reference_configs(suite.configs) == [Config(6, 4, 2, 1)]
