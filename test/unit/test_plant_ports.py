"""The plant session's ROS ports: FruitDetections -> regions, bad entries left out."""
import math

from eyeinhand.msg import FruitDetections
from eyeinhand.ros.plant_ports import regions_from_msg


def test_regions_from_detections_drop_non_finite_and_empty_entries():
    msg = FruitDetections(image_width=640, image_height=480, centre_x=[100.0, math.nan, 300.0],
                          centre_y=[120.0, 50.0, 200.0], area_px=[900.0, 400.0, 0.0], bbox_x=[85.0, 40.0, 290.0],
                          bbox_y=[105.0, 40.0, 190.0], bbox_width=[30.0, 20.0, 20.0], bbox_height=[30.0, 20.0, 20.0],
                          ripeness=["ripe", "ripe", "unripe"])
    msg.header.stamp.secs, msg.header.stamp.nsecs = 12, 500000000
    frame = regions_from_msg(msg)
    assert frame.stamp_s == 12.5 and (frame.image_width, frame.image_height) == (640, 480)
    assert [r.cog for r in frame.regions] == [(100.0, 120.0)]
    assert frame.regions[0].bbox == (85, 105, 30, 30) and frame.regions[0].ripeness == "ripe"


def test_mismatched_arrays_give_only_the_complete_entries():
    msg = FruitDetections(centre_x=[10.0, 20.0], centre_y=[10.0], area_px=[50.0, 50.0], bbox_x=[5.0, 15.0],
                          bbox_y=[5.0, 5.0], bbox_width=[10.0, 10.0], bbox_height=[10.0, 10.0], ripeness=["ripe"] * 2)
    assert len(regions_from_msg(msg).regions) == 1

