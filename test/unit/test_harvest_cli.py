"""`eyeinhand harvest`: bad input is one line before anything is started; summaries and the bag scorer."""
from __future__ import annotations

import pytest

from eyeinhand import cli
from eyeinhand.errors import InputError
from eyeinhand.eval import harvest
from eyeinhand.eval.bag_rescore import score_bag


def test_missing_scene_is_one_line(capsys):
    assert cli.main(["harvest", "--scene", "/no/such/scene.yaml", "--json"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no scene file /no/such/scene.yaml" in err


def test_invalid_scene_names_the_field(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("plant: {position: [1.0, -0.5, -0.92]}\nfruits: [{position: [1.0, -0.5], diameter_m: 0.09}]\n")
    assert cli.main(["harvest", "--scene", str(bad)]) == 1
    err = capsys.readouterr().err
    assert "fruits[0]" in err and "Traceback" not in err


def test_negative_seed_is_refused(tmp_path):
    from eyeinhand.config import CONFIG_DIR
    with pytest.raises(InputError, match="--seed must be >= 0"):
        harvest.scene_launch_args(CONFIG_DIR / "scenes" / "default.yaml", -3, tmp_path)


def test_scene_args_give_the_operator_knowledge_only(tmp_path):
    from eyeinhand.config import CONFIG_DIR
    args, summary = harvest.scene_launch_args(CONFIG_DIR / "scenes" / "default.yaml", 7, tmp_path)
    assert summary == {"scene": "default", "seed": 7}
    joined = " ".join(args)
    assert "plant_position:=[1.170000, -0.500000]" in joined and "home_pose:=[0.7000000" in joined
    assert "1.10" not in joined.replace("1.170000", "")  # the fruit's x never reaches the control nodes


def test_summary_lines():
    result = {"scene": "s", "seed": 1, "success": True, "reached": True, "pixel_error_px": 3.0,
              "lateral_error_mm": 1.2, "stop_distance_mm": 40.0, "stem_contact": False, "cycle_time_s": 20.0,
              "wall_time_s": 60.0, "states": [["MoveToHome", 3.0]], "failure": None}
    text = "\n".join(harvest.summary_lines(result))
    assert "SUCCESS" in text and "1.2 mm" in text and "MoveToHome" in text


def test_score_bag_of_a_missing_file():
    with pytest.raises(InputError, match="no bag file"):
        score_bag("/no/such.bag")


def test_bag_score_equals_the_live_score_of_the_same_messages(tmp_path):
    """A bag written with Debian's rosbag scores (via rosbags) exactly like the records it holds."""
    import rosbag
    import rospy
    from geometry_msgs.msg import Point, Pose, Quaternion
    from sensor_msgs.msg import CameraInfo
    from std_msgs.msg import String

    from eyeinhand.eval import messages
    from eyeinhand.eval.cycle_score import score_cycle
    from eyeinhand.msg import FruitFeatures, SimGroundTruth, State

    path = tmp_path / "cycle.bag"
    states, truths = [], []
    with rosbag.Bag(str(path), "w") as bag:
        info = CameraInfo(K=[517.0, 0, 320, 0, 517.0, 240, 0, 0, 1])
        bag.write(messages.CAMERA_INFO_TOPIC, info, rospy.Time(1))
        for t, name in [(1.0, "ColdBoot"), (2.0, "Ready"), (3.0, "MoveToHome"), (6.5, "ScanPlant"),
                        (11.0, "VisualServo"), (25.25, "Ready")]:
            msg = State(name=name, description=f"{name} state")
            msg.header.stamp = rospy.Time.from_sec(t)
            bag.write(messages.STATE_TOPIC, msg, msg.header.stamp)
            states.append(msg)
        for k in range(130):
            t = 0.2 * k
            x = 0.70 + 0.32 * min(1.0, t / 25.0)
            gt = SimGroundTruth(fruit_centre=Point(1.10, -0.50, 0.20), fruit_radius=0.045, stem_contact=False,
                                camera_pose=Pose(Point(x, -0.503, 0.196), Quaternion(-0.5, 0.5, -0.5, 0.5)))
            gt.header.stamp = rospy.Time.from_sec(t)
            bag.write(messages.TRUTH_TOPIC, gt, gt.header.stamp)
            truths.append(gt)
        bag.write(messages.SERVO_RESULT_TOPIC, String(data='{"reason": "fruit reached"}'), rospy.Time(26))
        bag.write(messages.FEATURES_TOPIC, FruitFeatures(found=False), rospy.Time(1))
    live = score_cycle([messages.state_event(m) for m in states], [messages.truth_sample(m) for m in truths],
                       517.0, 517.0, features=[messages.feature_sample(FruitFeatures(found=False))])
    offline = score_bag(path)
    assert offline.pop("servo_result") == {"reason": "fruit reached"}
    assert offline == live
    assert live["success"], live
    assert live["cycle_time_s"] == 22.25 and live["lateral_error_mm"] == 5.0
