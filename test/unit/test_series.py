"""eyeinhand harvest-series: its TRIALS.json is checked before any graph starts, each bad entry named."""
import pytest

from eyeinhand import cli
from eyeinhand.errors import InputError
from eyeinhand.eval.series import check_trials


def test_good_trials_pass_with_numbers_as_floats():
    trials = check_trials([{"scene": "a.yaml", "seed": 2, "approach_max_speed_mps": 0, "track_target": False},
                           {"scene": "b.yaml", "record": None, "push_cm": 3}])
    assert trials[0]["approach_max_speed_mps"] == 0.0 and isinstance(trials[0]["approach_max_speed_mps"], float)
    assert trials[1]["push_cm"] == 3.0 and trials[1]["record"] is None


@pytest.mark.parametrize("data, words", [
    ([], "non-empty list"),
    ({"scene": "a.yaml"}, "non-empty list"),
    ([{"seed": 1}], "trial 0: a mapping with at least 'scene'"),
    ([{"scene": "a.yaml"}, {"scene": "b.yaml", "strategy": "views"}], "trial 1: unknown key(s) strategy"),
    ([{"scene": "a.yaml", "seed": "one"}], "trial 0: seed must be an integer"),
    ([{"scene": "a.yaml", "seed": True}], "trial 0: seed must be an integer"),
    ([{"scene": "a.yaml", "track_target": 1}], "track_target must be true or false"),
    ([{"scene": "a.yaml", "push_cm": float("nan")}], "push_cm must be a finite number"),
    ([{"scene": "a.yaml", "approach_max_speed_mps": 2.0}], "approach_max_speed_mps must be in"),
])
def test_bad_trials_are_one_line_naming_the_trial(data, words):
    with pytest.raises(InputError) as err:
        check_trials(data)
    assert words in str(err.value) and "\n" not in str(err.value)


def test_a_missing_trials_file_is_a_one_line_error(tmp_path, capsys):
    assert cli.main(["harvest-series", str(tmp_path / "none.json")]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("eyeinhand harvest-series:") and "none.json" in err and "\n" not in err
