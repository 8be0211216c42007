"""fruit_detection_node's ~detections message from the real detectors, as the world model reads it."""
import numpy as np
import pytest
from std_msgs.msg import Header
from test_detection_regions import GREEN, RED, image
from test_world_model import CAMERA, camera_pose

from eyeinhand.detection import registry
from eyeinhand.detection.regions import RegionDetector
from eyeinhand.detection.stems import StemDetector
from eyeinhand.ros.fruit_detection import detections_to_msg
from eyeinhand.ros.world_model import detections_from_msg, stems_from_msg
from eyeinhand.world.model import View, WorldModel, check_detection, check_stem_detection


def test_the_world_model_reads_every_region_of_the_detector():
    config = registry.load_config()
    detector, stem_detector = RegionDetector.from_config(config), StemDetector.from_config(config)
    rgb = image((RED, (200, 200), 40), (RED, (450, 150), 25), (GREEN, (320, 380), 30))
    rgb[20:460, 560:580] = (135, 98, 64)   # a wooden stem
    found, stems = detector.detect(rgb), stem_detector.detect(rgb)
    msg = detections_to_msg(found, stems, Header(frame_id="eih_camera_optical"), detector.description)
    assert msg.detector == "ripe:cielab_blob yellow:hsv_range unripe:hsv_range"
    assert list(msg.depth) == [] and len(msg.mean_red) == 3
    records = detections_from_msg(msg)
    assert [d.ripeness for d in records] == ["ripe", "ripe", "unripe"]
    for record, region in zip(records, found.regions):
        check_detection(record, CAMERA)
        assert record.centre_px == region.centre_px and record.depth_m is None
    (stem,) = stems_from_msg(msg)
    check_stem_detection(stem, CAMERA)
    assert stem.start_px[0] == pytest.approx(569.5, abs=1.5) and stem.width_px == pytest.approx(20, abs=2)
    update = WorldModel().update(View(0.0, camera_pose(0.0), CAMERA), records, [stem])
    assert len(update.created) == 3 and update.stems == (0,)   # one view places no stem
    assert records[0].centre_px == pytest.approx((200, 200), abs=0.5) and np.isfinite(records[0].area_px)
