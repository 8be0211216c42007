"""The views section's numbers (eyeinhand.bench.sections.views_result) and its report block, from trial results
shaped as `eyeinhand harvest --json` prints them."""
from __future__ import annotations

from eyeinhand.bench import report
from eyeinhand.bench.sections import views_result


def trial(split, kind, variant, states, success=False, views=None, cycle=30.0, failure=None):
    servo = {"reason": "fruit reached", "view_search": {"views": views}} if views is not None else None
    return {"id": f"{split}-{kind}-{variant}-{len(states)}", "scene": "s.yaml", "seed": 1, "split": split, "kind": kind,
            "variant": variant, "states": states, "success": success, "cycle_time_s": cycle, "servo_result": servo,
            "failure": failure if not success else None}


SCAN = [["MoveToHome", 4.0], ["ScanPlant", 5.0]]
TRIALS = [
    trial("test", "view", "fixed", SCAN, failure="the fruit was not reached (cycle ended from ScanPlant)"),
    trial("test", "view", "fixed", SCAN, failure="the fruit was not reached (cycle ended from ScanPlant)"),
    trial("test", "view", "planner", SCAN + [["PlanView", 6.0], ["VisualServo", 12.0]], True, views=1),
    trial("test", "view", "planner", SCAN + [["PlanView", 9.0], ["VisualServo", 12.0], ["Error", 0.0]], views=None,
          failure="Error: VisualServo: start pose not reached"),
    trial("test", "view", "mts", SCAN + [["MoveToSee", 14.0], ["Error", 0.0]], failure="Error: MoveToSee: no gradient"),
    trial("test", "view", "mts", SCAN + [["MoveToSee", 11.0], ["VisualServo", 10.0]], True, views=4),
    trial("test", "none", "planner", SCAN + [["PlanView", 3.0], ["Error", 0.0]], cycle=12.5,
          failure="Error: PlanView: fruit not found after 0 view(s): IK failed for every one"),
    trial("train", "view", "planner", SCAN + [["PlanView", 5.0], ["VisualServo", 12.0]], True, views=3),
]


def test_rates_views_and_times_per_strategy_with_train_apart():
    values = views_result(TRIALS).values
    assert values["views.fixed_found_rate"] == 0.0 and values["views.fixed_harvest_rate"] == 0.0
    assert values["views.planner_found_rate"] == 1.0 and values["views.planner_harvest_rate"] == 0.5
    assert values["views.mts_found_rate"] == 0.5
    assert values["views.extra_views_median"] == 1          # the trial whose count was published
    assert values["views.extra_time_s_median"] == 7.5       # PlanView time of the found trials
    assert values["views.noview_gave_up_rate"] == 1.0 and values["views.noview_cycle_time_s_max"] == 12.5
    assert values["views.none_end_s_median"] == 12.5
    assert values["views.none_end_reason"] == "PlanView: fruit not found after N view(s): IK failed for every one"
    assert values["views.train.planner_found_rate"] == 1.0 and values["views.train.extra_views_median"] == 3
    assert values["views.train.fixed_found_rate"] is None    # no such trials


def test_report_has_the_table_and_the_plot(tmp_path):
    res = views_result(TRIALS)
    report.write([res], tmp_path, "quick")
    text = (tmp_path / "report.md").read_text()
    assert "| test / view | planner | 2 | 1 | 0.5 | 1 | 7.5 |" in text
    assert (tmp_path / "views.png").stat().st_size > 1000
