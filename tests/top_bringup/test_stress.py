"""demo-stress names where the completed runs' tables disagree."""

from top_bringup.stress import metric_differences


def test_identical_tables_have_no_differences():
    t = {"top": {"success": True, "time_cost": 64.8}}
    assert metric_differences([t, dict(t), {"top": dict(t["top"])}]) == []
    assert metric_differences([]) == []


def test_each_differing_metric_and_missing_controller_is_named_with_both_values():
    first = {"top": {"success": True, "time_cost": 64.8}, "fixed:0.01": {"success": True}}
    other = {"top": {"success": True, "time_cost": 64.82}}
    d = metric_differences([first, other])
    assert {"run": 1, "controller": "top", "metric": "time_cost", "first": 64.8, "this": 64.82} in d
    assert {"run": 1, "controller": "fixed:0.01", "metric": None, "first": True, "this": False} in d
    assert len(d) == 2
