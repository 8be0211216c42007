"""fruit_detection_node's ~detections message from the real region detector, as the world model reads it."""
import numpy as np
import pytest
from std_msgs.msg import Header
from test_detection_regions import GREEN, RED, image
from test_world_model import CAMERA, camera_pose

from eyeinhand.detection import registry
from eyeinhand.detection.regions import RegionDetector
from eyeinhand.ros.fruit_detection import detections_to_msg
from eyeinhand.ros.world_model import detections_from_msg
from eyeinhand.world.model import View, WorldModel, check_detection


def test_the_world_model_reads_every_region_of_the_detector():
    detector = RegionDetector.from_config(registry.load_config())
    found = detector.detect(image((RED, (200, 200), 40), (RED, (450, 150), 25), (GREEN, (320, 380), 30)))
    msg = detections_to_msg(found, Header(frame_id="eih_camera_optical"), detector.description)
    assert msg.detector == "ripe:cielab_blob yellow:hsv_range unripe:hsv_range"
    assert list(msg.depth) == [] and len(msg.mean_red) == 3
    records = detections_from_msg(msg)
    assert [d.ripeness for d in records] == ["ripe", "ripe", "unripe"]
    for record, region in zip(records, found.regions):
        check_detection(record, CAMERA)
        assert record.centre_px == region.centre_px and record.depth_m is None
    update = WorldModel().update(View(0.0, camera_pose(0.0), CAMERA), records)
    assert len(update.created) == 3
    assert records[0].centre_px == pytest.approx((200, 200), abs=0.5) and np.isfinite(records[0].area_px)
