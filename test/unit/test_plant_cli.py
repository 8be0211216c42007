"""eyeinhand harvest-plant's visits: each in a process of its own, the fruits picked on one gone on the next."""
import argparse
import sys

import pytest

from eyeinhand.errors import InputError
from eyeinhand.eval import plant

# a stand-in for `harvest-plant --one-visit`: scores the scene it is given, picking fruit 0 on visit 1
VISIT = """
import json, sys, yaml
scene = yaml.safe_load(open(sys.argv[1]))
fruits = [{"index": 0, "harvested": scene["visit"] == 1}, {"index": 1, "harvested": False}]
print(json.dumps({"visit": scene["visit"], "harvested_before": scene["harvested"], "fruits": fruits,
                  "session_time_s": 40.0 if scene["visit"] == 1 else 10.0}))
"""


def arguments(tmp_path, **change):
    values = {"scene": str(plant.PLANT_SCENE), "seed": 3, "visit": 3, "approach_max_speed": None,
              "timeout": 30.0, "keep_logs": False, "map_file": str(tmp_path / "map.sqlite"), "one_visit": False,
              "record": None}
    return argparse.Namespace(**{**values, **change})


def test_each_visit_runs_apart_and_sees_what_the_visits_before_picked(tmp_path, monkeypatch):
    monkeypatch.setattr(plant, "visit_command", lambda scene, map_file, args: [sys.executable, "-c", VISIT, str(scene)])
    out = plant.run_visits(arguments(tmp_path))
    assert [v["visit"] for v in out["visits"]] == [1, 2, 3]
    assert [v["harvested_before"] for v in out["visits"]] == [[], [0], [0]]
    assert out["visit"] == 3 and out["revisit_time_ratio"] == 0.25


@pytest.mark.parametrize("change,message", [({"visit": 0}, "--visit must be in"), ({"seed": -1}, "--seed must be"),
                                            ({"scene": "/no/such.yaml"}, "no scene file")])
def test_bad_arguments_are_one_line(tmp_path, change, message):
    with pytest.raises(InputError, match=message):
        plant.run_visits(arguments(tmp_path, **change))


def test_one_visit_needs_a_map_file(tmp_path):
    with pytest.raises(InputError, match="--one-visit needs --map-file"):
        plant.run(arguments(tmp_path, one_visit=True, map_file=None))


def test_record_gives_each_visit_its_own_bag_in_the_folder(tmp_path):
    args = arguments(tmp_path, record=str(tmp_path / "bags"))
    cmd = plant.visit_command(tmp_path / "plant_seed3_visit2.yaml", tmp_path / "map.sqlite", args)
    assert cmd[cmd.index("--record") + 1] == str((tmp_path / "bags" / "plant_seed3_visit2.bag").resolve())
    assert "--record" not in plant.visit_command(tmp_path / "plant_seed3_visit2.yaml", tmp_path / "m", arguments(
        tmp_path))
