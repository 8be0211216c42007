"""eyeinhand score BAG: offline re-scoring of a bag written here with Debian's rosbag API, read with rosbags."""
from __future__ import annotations

import json

import pytest

from eyeinhand import cli
from eyeinhand.eval import messages
from eyeinhand.eval.cycle_score import score_cycle

CAMERA_AT_HOME_X = 0.70


def camera_x(t: float) -> float:
    """Home until t = 7 s (ScanPlant from 6.5 s), then the scan moves 5 cm away; the approach from 11 s."""
    if t < 7.0:
        return CAMERA_AT_HOME_X
    if t < 11.0:
        return CAMERA_AT_HOME_X + 0.05
    return CAMERA_AT_HOME_X + 0.05 + 0.27 * min(1.0, (t - 11.0) / 14.0)


def write_bag(path, seen_from_home: bool, with_features: bool = True, run_info: dict | None = None):
    """A cycle recorded like eyeinhand harvest --record; returns the records the live monitor would hold."""
    import rosbag
    import rospy
    from geometry_msgs.msg import Point, Pose, Quaternion
    from sensor_msgs.msg import CameraInfo
    from std_msgs.msg import String

    from eyeinhand.msg import FruitFeatures, SimGroundTruth, State

    states, truths, feats = [], [], []
    with rosbag.Bag(str(path), "w") as bag:
        bag.write(messages.CAMERA_INFO_TOPIC, CameraInfo(K=[517.0, 0, 320, 0, 517.0, 240, 0, 0, 1]), rospy.Time(1))
        if run_info is not None:
            bag.write(messages.RUN_INFO_TOPIC, String(data=json.dumps(run_info)), rospy.Time(1))
        for t, name in [(1.0, "ColdBoot"), (2.0, "Ready"), (3.0, "MoveToHome"), (6.5, "ScanPlant"),
                        (11.0, "VisualServo"), (25.25, "Ready")]:
            msg = State(name=name, description=name)
            msg.header.stamp = rospy.Time.from_sec(t)
            bag.write(messages.STATE_TOPIC, msg, msg.header.stamp)
            states.append(msg)
        for k in range(130):
            t = 0.2 * k
            gt = SimGroundTruth(scene="unit", fruit_centre=Point(1.10, -0.50, 0.20), fruit_radius=0.045,
                                camera_pose=Pose(Point(camera_x(t), -0.503, 0.196), Quaternion(-0.5, 0.5, -0.5, 0.5)))
            gt.header.stamp = rospy.Time.from_sec(t)
            bag.write(messages.TRUTH_TOPIC, gt, gt.header.stamp)
            truths.append(gt)
        for k in range(500):
            t = 0.05 * k
            # the fruit shows up only once the camera has left home, unless seen_from_home
            found = (t >= 8.0) or (seen_from_home and t >= 6.0)
            f = FruitFeatures(found=found, size_px=4000 if found else 0)
            f.header.stamp = rospy.Time.from_sec(t)
            if with_features:
                bag.write(messages.FEATURES_TOPIC, f, f.header.stamp)
            feats.append(f)
    return states, truths, feats


def live_score(states, truths, feats):
    return score_cycle([messages.state_event(m) for m in states], [messages.truth_sample(m) for m in truths],
                       517.0, 517.0, features=[messages.feature_sample(m) for m in feats])


@pytest.mark.parametrize("from_home", [True, False])
def test_score_cli_prints_the_live_result_and_the_viewpoint_keys(tmp_path, capsys, from_home):
    info = {"scene": "unit", "seed": 4, "strategy": "servo", "push_cm": 3.5}
    records = write_bag(tmp_path / "c.bag", from_home, run_info=info)
    status = cli.main(["score", str(tmp_path / "c.bag"), "--json"])
    out = json.loads(capsys.readouterr().out)
    live = live_score(*records)
    assert status == (0 if live["success"] else 1)
    assert live["success"] and live["detected_scan"] is True and live["detected_home"] is from_home
    # the keys of eyeinhand harvest --json (score + servo_result + run info + bag) minus the wall-clock ones
    harvest_keys = set(live) | {"servo_result", "scene", "seed", "strategy", "push_cm", "total_wall_time_s", "bag"}
    assert set(out) == harvest_keys - {"wall_time_s", "total_wall_time_s"}
    assert {k: out[k] for k in live if k != "wall_time_s"} == {k: v for k, v in live.items() if k != "wall_time_s"}
    assert {k: out[k] for k in info} == info
    assert out["bag"] == str((tmp_path / "c.bag").resolve())


def test_a_bag_without_run_info_infers_the_strategy(tmp_path, capsys):
    write_bag(tmp_path / "old.bag", True)
    cli.main(["score", str(tmp_path / "old.bag"), "--json"])
    out = json.loads(capsys.readouterr().out)
    assert out["scene"] == "unit" and out["strategy"] == "servo" and out["seed"] is None


def test_bad_bags_are_one_line_errors(tmp_path, capsys):
    (tmp_path / "text.bag").write_text("not a bag\n")
    write_bag(tmp_path / "nofeatures.bag", True, with_features=False)
    for path, words in [(tmp_path / "missing.bag", "no bag file"), (tmp_path / "text.bag", "cannot read bag"),
                        (tmp_path / "nofeatures.bag", messages.FEATURES_TOPIC)]:
        status = cli.main(["score", str(path), "--json"])
        err = capsys.readouterr().err.strip()
        assert status != 0 and words in err and len(err.splitlines()) == 1, err
        assert "Traceback" not in err
