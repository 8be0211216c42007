"""eyeinhand.ros.world_model's message conversions and markers (no master needed)."""
import numpy as np
import pytest
import rospy
from scipy.spatial.transform import Rotation
from test_world_model import CAMERA, PLANT, camera_pose, detect, fuse
from visualization_msgs.msg import Marker

from eyeinhand.errors import InputError
from eyeinhand.msg import FruitDetections
from eyeinhand.ros.world_model import STATUS_COLOURS, detections_from_msg, fruit_to_msg, markers_of, stems_from_msg
from eyeinhand.world.model import WorldModel


def a_message(detections, depth=True):
    return FruitDetections(image_width=CAMERA.width, image_height=CAMERA.height,
                           centre_x=[d.centre_px[0] for d in detections], centre_y=[d.centre_px[1] for d in detections],
                           area_px=[d.area_px for d in detections], bbox_x=[d.bbox[0] for d in detections],
                           bbox_y=[d.bbox[1] for d in detections], bbox_width=[d.bbox[2] for d in detections],
                           bbox_height=[d.bbox[3] for d in detections], ripeness=[d.ripeness for d in detections],
                           depth=[d.depth_m or 0.0 for d in detections] if depth else [])


def test_detections_round_trip_and_unknown_depth():
    pose = camera_pose(0.0)
    with_depth = detect(pose, PLANT, depth=True)
    without = detect(pose, PLANT + [0, 0.1, 0])
    assert detections_from_msg(a_message([with_depth, without])) == [with_depth, without]  # depth 0 = unknown
    assert [d.depth_m for d in detections_from_msg(a_message([with_depth], depth=False))] == [None]


def test_arrays_of_different_lengths_are_refused():
    msg = a_message([detect(camera_pose(0.0), PLANT)])
    msg.ripeness = []
    with pytest.raises(InputError, match="different lengths.*ripeness"):
        detections_from_msg(msg)
    msg = a_message([detect(camera_pose(0.0), PLANT)])
    msg.depth = [0.3, 0.4]
    with pytest.raises(InputError, match="depth"):
        detections_from_msg(msg)
    msg.stem_start_x, msg.stem_start_y, msg.stem_end_x, msg.stem_end_y = [10.0], [20.0], [10.0], []
    msg.stem_width_px = [5.0]
    with pytest.raises(InputError, match="stem arrays.*stem_end_y"):
        stems_from_msg(msg)
    msg.stem_end_y = [200.0]
    assert [(s.start_px, s.end_px, s.width_px) for s in stems_from_msg(msg)] == [((10.0, 20.0), (10.0, 200.0), 5.0)]


def test_map_message_and_markers():
    model = WorldModel()
    fuse(model, [PLANT, PLANT + [0, 0.1, 0]], [-20.0, 20.0])
    model.set_status(2, "failed", "IK found no solution")
    model.add_stem(PLANT - [0.03, 0, 0.2], PLANT + [0.03, 0, 0.2], 0.008)
    msg = fruit_to_msg(model.fruit(2))
    assert (msg.id, msg.status, msg.reason, msg.times_seen, len(msg.views)) == (2, "failed", "IK found no solution",
                                                                                2, 2)
    np.testing.assert_allclose(msg.covariance, model.fruit(2).covariance.ravel())
    assert not msg.confirmed   # seen twice
    confirmed = WorldModel()
    fuse(confirmed, [PLANT], np.linspace(-25.0, 25.0, 10))
    assert fruit_to_msg(confirmed.fruit(1)).confirmed
    markers = markers_of(model.fruits(), model.stems(), "base", rospy.Time(5), 0.8).markers
    assert markers[0].action == Marker.DELETEALL
    by_key = {(m.ns, m.id): m for m in markers[1:]}
    assert set(by_key) == {("fruits", 1), ("fruits", 2), ("labels", 1), ("labels", 2), ("stems", 3)}
    assert (by_key[("fruits", 2)].color.r, by_key[("fruits", 2)].color.g) == STATUS_COLOURS["failed"][:2]
    assert by_key[("labels", 2)].text == "2 failed"
    stem = by_key[("stems", 3)]
    axis = np.array([0.06, 0.0, 0.4])
    assert stem.scale.z == pytest.approx(np.linalg.norm(axis)) and stem.scale.x == pytest.approx(0.016)
    q = stem.pose.orientation   # the cylinder's z axis along the stem
    np.testing.assert_allclose(Rotation.from_quat([q.x, q.y, q.z, q.w]).apply([0, 0, 1]), axis / np.linalg.norm(axis),
                               atol=1e-9)
    np.testing.assert_allclose([stem.pose.position.x, stem.pose.position.y, stem.pose.position.z], PLANT, atol=1e-12)
    assert all(m.header.frame_id == "base" for m in markers)
    assert all(m.header.stamp == rospy.Time(5) for m in markers[1:])
