"""The bench's persistent trials (launch: reset): which trials a series takes, how a series that stops early is
continued, and the fresh-vs-reset comparison of the harvest section."""
import json
import subprocess

import pytest

from eyeinhand.bench import sections


def trial(k, extra=(), variant=""):
    return {"id": f"t{k}", "scene": f"config/scenes/paper/loc0{k}_low.yaml", "seed": 1, "variant": variant,
            "bag": f"/nowhere/bags/t{k}.bag", "extra_args": list(extra)}


def test_servo_trials_become_series_entries_and_other_strategies_stay_fresh():
    entry = sections.series_trial(trial(1, ["--approach-max-speed", "0.1", "--no-target-tracking"]))
    assert entry["approach_max_speed_mps"] == 0.1 and entry["track_target"] is False
    assert entry["seed"] == 1 and entry["record"] == "/nowhere/bags/t1.bag"
    assert entry["scene"].endswith("loc01_low.yaml")
    assert sections.series_trial(trial(2, ["--strategy", "servo", "--push-cm", "3.5"]))["push_cm"] == 3.5
    assert sections.series_trial(trial(3, ["--strategy", "look-and-move", "--push-cm", "3.5"])) is None
    assert sections.series_trial(trial(4, ["--renderer", "tiny"])) is None


class FakeSeries:
    """harvest-series stand-in: runs at most ``per_call`` trials per call, then exits 3 as a broken series does."""

    def __init__(self, per_call):
        self.per_call, self.calls = per_call, []

    def run(self, args, timeout_s, **kwargs):
        entries = json.loads(open(args[2]).read())
        self.calls.append([e["scene"] for e in entries])
        ran = entries[:self.per_call.pop(0)]
        lines = [json.dumps({"success": True, "reached": True, "scene": "echo", "series_index": i})
                 for i, _ in enumerate(ran)]
        code = 0 if len(ran) == len(entries) else 3
        return subprocess.CompletedProcess(args, code, "\n".join(lines), "the series stopped: reset refused")


def test_a_series_that_stops_early_is_continued_and_one_that_runs_nothing_fails_its_first_trial(tmp_path,
                                                                                                   monkeypatch):
    fake = FakeSeries([2, 0, 3])
    monkeypatch.setattr(sections.CHILDREN, "run", fake.run)
    chunk = [{**trial(k), "bag": str(tmp_path / "bags" / f"t{k}.bag")} for k in range(1, 7)]
    results = sections.run_chunk(chunk, 10.0, None)
    assert [r["id"] for r in results] == [f"t{k}" for k in range(1, 7)]  # every trial, in order
    assert [len(c) for c in fake.calls] == [6, 4, 3]  # t1, t2 ran; t3 failed alone; t4-t6 in a new series
    assert [r["success"] for r in results] == [True, True, False, True, True, True]
    assert "reset refused" in results[2]["failure"] and results[2]["launch"] == "reset"
    assert results[0]["scene"] == chunk[0]["scene"]  # the trial's own fields win over the run's echo


def test_run_trials_splits_series_over_the_workers_and_keeps_the_input_order(tmp_path, monkeypatch):
    chunks = []
    monkeypatch.setattr(sections, "run_chunk", lambda c, t, p: chunks.append([x["id"] for x in c]) or
                        [{**x, "launch": "reset"} for x in c])
    monkeypatch.setattr(sections, "run_trial", lambda t, timeout_s: {**t, "launch": "fresh"})
    trials = [trial(1), trial(2, ["--strategy", "look-and-move"]), trial(3), trial(4), trial(5)]
    cfg = {"workers": 2, "trial_timeout_s": 10, "launch": "reset"}
    out = sections.run_trials(trials, cfg, None)
    assert [t["id"] for t in out] == ["t1", "t2", "t3", "t4", "t5"]
    assert sorted(chunks) == [["t1", "t4"], ["t3", "t5"]]
    assert [t["launch"] for t in out] == ["reset", "fresh", "reset", "reset", "reset"]
    assert {t["launch"] for t in sections.run_trials(trials, {**cfg, "launch": "fresh"}, None)} == {"fresh"}
    with pytest.raises(sections.EyeInHandError, match="fresh or reset"):
        sections.run_trials(trials, {**cfg, "launch": "again"}, None)


def test_the_harvest_section_reports_fresh_and_reset_side_by_side():
    def run(k, launch, lateral, cpu, wall, success=True):
        return {"scene": f"s{k}", "seed": 1, "variant": "", "occlusion": "low", "launch": launch, "success": success,
                "reached": True, "lateral_error_mm": lateral, "cycle_time_s": 20.0, "cpu_s": cpu,
                "total_wall_time_s": wall, "compared": launch == "fresh"}
    trials = [run(1, "reset", 2.0, 36.0, 60.0), run(2, "reset", 3.0, 38.0, 62.0, success=False),
              run(1, "fresh", 2.5, 48.0, 80.0), run(2, "fresh", 3.0, 50.0, 84.0)]
    result = sections.harvest_result(trials)
    assert result.values["harvest.trials"] == 2  # the section's own numbers: the reset trials only
    values = {k.removeprefix("harvest.launch."): v for k, v in result.values.items() if k.startswith("harvest.launch.")}
    assert values["fresh.success_rate"] == 1.0 and values["reset.success_rate"] == 0.5
    assert values["reset_over_fresh.cpu_s"] == pytest.approx(37.0 / 49.0)
    assert values["reset_over_fresh.wall_s"] == pytest.approx(61.0 / 82.0)
    assert values["pairs"] == 2 and values["success_agreement"] == 0.5
    assert values["lateral_diff_mm_median"] == pytest.approx(0.25)
    assert len(result.details["trials"]) == 4  # kept for --rewrite


def test_the_report_has_the_side_by_side_table(tmp_path):
    from eyeinhand.bench import report

    trials = [{"id": f"t{k}-{launch}", "scene": "s", "seed": k, "variant": "", "occlusion": "low", "launch": launch,
               "success": True, "reached": True, "lateral_error_mm": 2.0, "cycle_time_s": 20.0, "cpu_s": cpu,
               "total_wall_time_s": 60.0, "compared": launch == "fresh"} for k in (1, 2)
              for launch, cpu in (("reset", 36.0), ("fresh", 48.0))]
    report.write([sections.harvest_result(trials)], tmp_path, "quick")
    text = (tmp_path / "report.md").read_text()
    assert "### Fresh launch vs reset between trials" in text
    assert "| reset | 2 | 100% | 2 | 20 | 36 / 36 | 60 / 60 |" in text
    assert "| fresh | 2 | 100% | 2 | 20 | 48 / 48 | 60 / 60 |" in text
    assert "Reset over fresh: CPU 0.75" in text


def test_the_comparison_runs_both_launches_at_once_on_half_the_workers_each(tmp_path, monkeypatch):
    scenes = tmp_path / "scenes"
    scenes.mkdir()
    for k in range(4):
        (scenes / f"loc{k}_low.yaml").write_text("name: x\n")
    settings = {"harvest": {"scenes": str(scenes / "*.yaml"), "seeds": [1], "quick_seeds": [1], "quick_scenes": 4,
                            "workers": 2, "trial_timeout_s": 1, "launch": "reset", "compare_launch": True}}
    monkeypatch.setattr(sections, "PACKAGE_ROOT", tmp_path)
    seen = []

    def pool(func, items, workers, progress=None):
        seen.extend((kind, [t["id"] for t in group]) for kind, group in items)
        return [[{**t, "launch": "reset" if kind == "series" else "fresh", "success": True} for t in group]
                for kind, group in items]

    monkeypatch.setattr(sections, "parallel_map", pool)
    result = sections.harvest(sections.Options(quick=False, out_dir=tmp_path / "out", settings=settings))
    # one series of the four trials beside the four fresh copies, interleaved so that the pool's two workers
    # take the series and a fresh trial first
    assert seen[0][0] == "series" and len(seen[0][1]) == 4 and seen[1][0] == "fresh"
    assert sorted(kind for kind, _ in seen) == ["fresh"] * 4 + ["series"]
    assert result.values["harvest.trials"] == 4 and result.values["harvest.launch.pairs"] == 4
