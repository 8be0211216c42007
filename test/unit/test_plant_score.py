"""Scoring a whole-plant session from ground truth (eval/plant_score) and the bench's plant summary."""
import numpy as np
import pytest

from eyeinhand.bench.sections import plant_summary
from eyeinhand.eval.cycle_score import StateEvent, TruthSample
from eyeinhand.eval.plant_score import HarvestEvent, MappedFruit, reachable_fruits, reference_point, score_session
from eyeinhand.sim import Scene
from eyeinhand.sim.kinematics import Kinematics

SCENE = {"name": "three", "seed": 1, "plant": {"position": [1.16, -0.50, -0.92]}, "leaves": {"count": 0},
         "robot_home": [0.72, -0.50, 0.25, 0.0, 0.7071068, 0.0, 0.7071068],
         "fruits": [{"position": [1.08, -0.50, 0.25], "kind": "red"},          # in front, reachable
                    {"position": [1.08, -0.41, 0.25], "kind": "green"},        # unripe neighbour
                    {"position": [1.26, -0.50, 0.25], "kind": "red"},          # behind the pole
                    {"position": [1.08, -0.59, 0.18], "kind": "red"}]}         # in front, reachable


@pytest.fixture(scope="module")
def kinematics():
    return Kinematics.from_urdf()


def test_reachable_fruits_are_in_front_and_clear_of_the_pole(kinematics):
    scene = Scene.from_dict(SCENE)
    assert reachable_fruits(scene, reference_point(scene), kinematics) == [True, True, False, True]


def states(*pairs):
    return [StateEvent(t, name) for name, t in pairs]


def truth(times_contacts):
    return [TruthSample(t, np.zeros(3), 0.045, np.eye(4), c) for t, c in times_contacts]


def test_session_score_counts_from_ground_truth():
    scene = Scene.from_dict(SCENE)
    trace = states(("Ready", 1.0), ("MoveToHome", 2.0), ("MapPlant", 4.0), ("SelectFruit", 9.0), ("Ready", 42.0))
    events = [HarvestEvent(15.0, 0, "red", 0.002, 0.04, True),
              HarvestEvent(24.0, 1, "green", 0.02, 0.05, False),   # an approach that ended at the unripe one
              HarvestEvent(30.0, 3, "red", 0.003, 0.05, True),
              HarvestEvent(50.0, 3, "red", 0.003, 0.05, True)]     # after the session: not counted
    contacts = truth([(10.0, False), (11.0, True), (11.5, True), (12.0, False), (20.0, True), (60.0, True)])
    mapped = [MappedFruit(1, np.array([1.085, -0.50, 0.25]), "ripe", "harvested"),
              MappedFruit(2, np.array([1.08, -0.42, 0.25]), "unripe", "seen"),
              MappedFruit(3, np.array([1.08, -0.59, 0.19]), "ripe", "harvested")]
    out = score_session(scene, [True, True, False, True], trace, events, contacts, mapped, requested_s=1.5)
    assert out["fruits_ripe"] == 3 and out["fruits_ripe_reachable"] == 2 and out["fruits_harvested"] == 2
    assert out["harvest_rate"] == 1.0 and out["unripe_attempts"] == 1 and out["stem_contacts"] == 2
    assert out["time_per_fruit_s"] == [13.0, 15.0] and out["time_per_fruit_s_median"] == 14.0
    assert out["session_time_s"] == 40.0 and out["complete"]
    assert out["fruits_unmapped"] == 1  # the one behind the pole was never mapped
    assert out["map_error_mm_median"] == pytest.approx(10.0)
    by_index = {f["index"]: f for f in out["fruits"]}
    assert by_index[0]["harvested"] and by_index[0]["map_status"] == "harvested" and not by_index[2]["reachable"]


def test_a_revisit_scores_only_what_is_left_and_notices_a_harvested_fruit_attempted_again():
    scene = Scene.from_dict({**SCENE, "visit": 2, "harvested": [0, 3]})
    trace = states(("Ready", 0.5), ("MapPlant", 1.0), ("Ready", 8.0))
    mapped = [MappedFruit(1, np.array([1.08, -0.50, 0.25]), "ripe", "harvested"),
              MappedFruit(3, np.array([1.08, -0.59, 0.18]), "ripe", "attempted")]
    out = score_session(scene, [False, True, False, False], trace, [], [], mapped)
    assert out["fruits_on_plant"] == 2 and out["fruits_ripe"] == 1 and out["fruits_ripe_reachable"] == 0
    assert out["harvest_rate"] is None and out["harvested_again"] == 1


def test_an_error_makes_the_session_incomplete_with_its_cause():
    scene = Scene.from_dict(SCENE)
    trace = [StateEvent(1.0, "MoveToHome"), StateEvent(3.0, "Error", "MapPlant: no scan waypoint reached"),
             StateEvent(3.1, "Ready")]
    out = score_session(scene, [True] * 4, trace, [], [], [], requested_s=0.5)
    assert not out["complete"] and "no scan waypoint" in out["failure"]


def test_plant_summary_pools_the_first_visits_and_counts_every_visit():
    def visit(harvested, contacts=0, unripe=0, time=50.0, again=0):
        fruits = [{"kind": "red", "reachable": True, "harvested": h, "map_error_mm": 5.0} for h in harvested]
        return {"fruits_ripe": len(harvested), "fruits_ripe_reachable": len(harvested),
                "fruits_harvested": sum(harvested), "unripe_attempts": unripe, "stem_contacts": contacts,
                "session_time_s": time, "time_per_fruit_s": [10.0] * sum(harvested), "complete": True,
                "harvested_again": again, "fruits": fruits}

    trials = [{"visits": [visit([True, True]), visit([], unripe=1, time=20.0)], "revisit_time_ratio": 0.4},
              {"visits": [visit([True, False], contacts=1), visit([], time=30.0, again=1)],
               "revisit_time_ratio": 0.6}]
    out = plant_summary(trials)
    assert out["fruits_ripe_reachable"] == 4 and out["fruits_harvested"] == 3 and out["harvest_rate"] == 0.75
    assert out["unripe_attempts"] == 1 and out["stem_contacts"] == 1 and out["revisit_harvested_again"] == 1
    assert out["revisit_time_ratio"] == 0.5 and out["time_per_fruit_s_median"] == 10.0
    assert out["sessions"] == 2 and out["complete_sessions"] == 2


def test_plant_trials_keep_their_visits_and_the_section_reports_both_groups(monkeypatch, tmp_path):
    from eyeinhand.bench import report, sections

    visit = {"visit": 1, "fruits_ripe": 2, "fruits_ripe_reachable": 2, "fruits_harvested": 2, "unripe_attempts": 0,
             "stem_contacts": 0, "session_time_s": 30.0, "time_per_fruit_s": [12.0, 9.0], "complete": True,
             "fruits": [{"kind": "red", "reachable": True, "harvested": True, "map_error_mm": 6.0}] * 2}
    printed = {"visits": [{**visit, "bag": "v1.bag"},
                          {**visit, "visit": 2, "fruits_harvested": 0, "session_time_s": 9.0, "bag": "v2.bag"}],
               "revisit_time_ratio": 0.3}
    commands = []
    monkeypatch.setattr(sections, "run_json", lambda args, timeout_s, result: commands.append(args) or {
        **result, **printed})
    # the bags' offline scores: visit 1's identical, visit 2's map error differs
    monkeypatch.setattr(sections, "rescore", lambda bag, live: [] if bag == "v1.bag" else ["map_error_mm_median"])
    trials = [sections.run_plant_trial({"id": f"plant-{g}-s1", "group": g, "scene": "s.yaml", "seed": 1,
                                        "visit_count": 2, "bags": str(tmp_path / g)}, 60.0) for g in ("test", "train")]
    assert commands[0][commands[0].index("--record") + 1] == str(tmp_path / "test")
    result = sections.plant_result(trials)
    values = result.values
    report.write([result], tmp_path, "quick")
    text = (tmp_path / "report.md").read_text()
    assert "Whole-plant sessions" in text and "plant-train-s1" in text
    assert values["plant.harvest_rate"] == 1.0 and values["plant.train.fruits_harvested"] == 2
    assert values["plant.time_per_fruit_s_median"] == 10.5 and values["plant.revisit_time_ratio"] == 0.3
    assert set(sections.PLANT_KEYS) <= {k.removeprefix("plant.") for k in values}
    assert values["plant.bags_rescored"] == 2 and values["plant.rescore_mismatches"] == 1
    assert "| identical |" in text and "| map_error_mm_median |" in text


def test_a_session_that_never_returned_to_ready_is_incomplete():
    scene = Scene.from_dict(SCENE)
    trace = [StateEvent(0.5, "Ready"), StateEvent(1.0, "MoveToHome"), StateEvent(3.0, "MapPlant")]
    out = score_session(scene, [True] * 4, trace, [], [], [], requested_s=0.7)
    assert not out["complete"] and out["session_time_s"] is None and out["states"][-1][0] == "MapPlant"


def test_a_plant_bag_scores_like_the_live_visit_with_the_map_the_session_left(tmp_path):
    """A bag written with Debian's rosbag: `eyeinhand score` of it equals score_session of its records."""
    import json

    import rosbag
    import rospy
    from geometry_msgs.msg import Point, Pose, Quaternion
    from std_msgs.msg import String

    from eyeinhand.eval import bag_rescore, messages
    from eyeinhand.eval.plant_score import session_map
    from eyeinhand.msg import FruitDetections, FruitFeatures, FruitHypothesis, SimGroundTruth, State, WorldMap

    path = tmp_path / "visit1.bag"
    records = {"states": [], "truth": [], "events": [], "maps": []}
    with rosbag.Bag(str(path), "w") as bag:
        def write(topic, msg, t):
            bag.write(topic, msg, rospy.Time.from_sec(t))

        info = {"scene": "three", "seed": 1, "visit": 1, "plant": True, "scene_data": SCENE}
        write(messages.RUN_INFO_TOPIC, String(data=json.dumps(info)), 0.5)
        for t, name in [(1.0, "Ready"), (2.0, "MoveToHome"), (4.0, "MapPlant"), (9.0, "SelectFruit"),
                        (30.0, "Ready")]:
            msg = State(name=name)
            msg.header.stamp = rospy.Time.from_sec(t)
            write(messages.STATE_TOPIC, msg, t)
            records["states"].append(messages.state_event(msg))
        for k in range(20):
            gt = SimGroundTruth(fruit_centre=Point(1.08, -0.50, 0.25), fruit_radius=0.045, stem_contact=k == 7,
                                camera_pose=Pose(Point(0.8, -0.5, 0.25), Quaternion(-0.5, 0.5, -0.5, 0.5)))
            gt.header.stamp = rospy.Time.from_sec(2.0 * k)
            write(messages.TRUTH_TOPIC, gt, 2.0 * k)
            records["truth"].append(messages.truth_sample(gt))
        event = String(data=json.dumps({"time_s": 20.0, "fruit": 0, "kind": "red", "lateral_m": 0.003,
                                        "distance_m": 0.04, "detached": True}))
        write(messages.HARVEST_EVENTS_TOPIC, event, 20.0)
        records["events"].append(messages.harvest_event(event))
        for t, status in [(10.0, "seen"), (25.0, "harvested"), (31.0, "seen")]:   # the last comes after Ready
            world_map = WorldMap(fruits=[FruitHypothesis(id=1, position=Point(1.082, -0.50, 0.25), ripeness="ripe",
                                                         status=status)])
            world_map.header.stamp = rospy.Time.from_sec(t)
            write(messages.WORLD_MAP_TOPIC, world_map, t)
            records["maps"].append(messages.world_map(world_map))
        write(messages.FEATURES_TOPIC, FruitFeatures(found=False), 1.0)
        write("/fruit_detection_node/detections", FruitDetections(), 1.0)
    scene = Scene.from_dict(SCENE)
    mapped = session_map(records["maps"], records["states"])
    assert [m.status for m in mapped] == ["harvested"]
    live = score_session(scene, reachable_fruits(scene, reference_point(scene), Kinematics.from_urdf()),
                         records["states"], records["events"], records["truth"], mapped)
    live.update(scene="three", seed=1, visit=1)
    assert bag_rescore.is_plant_bag(path)
    offline = bag_rescore.score(str(path))
    assert offline.pop("bag") == str(path.resolve()) and offline == live
    assert live["fruits_harvested"] == 1 and live["stem_contacts"] == 1 and live["session_time_s"] == 28.0
