"""The rviz snapshot check finds the 3D view and tells robot and cloud pixels apart (synthetic screenshots)."""
import numpy as np

from eyeinhand.slam.rviz_check import BACKGROUND, analyse


def screenshot(robot=True, cloud=True):
    img = np.full((300, 400, 3), 230, np.uint8)            # panels
    img[20:280, 120:390] = BACKGROUND                      # the 3D view
    img[30:120, 10:110] = (40, 140, 40)                    # a camera image panel with red fruit
    img[60:80, 40:60] = (190, 20, 20)
    if robot:
        img[100:200, 150:190] = (184, 20, 20)               # a red link
        img[200:260, 150:230] = (60, 60, 62)                # a dark grey link
    if cloud:
        rng = np.random.default_rng(0)
        ys, xs = rng.integers(40, 260, 400), rng.integers(260, 380, 400)
        g = rng.integers(0, 200, 400)
        img[ys, xs] = np.stack([np.full(400, 255), g, np.full(400, 255)], 1)
    return img


def test_robot_and_cloud_are_counted_inside_the_view():
    result = analyse(screenshot())
    assert result["view_found"]
    assert result["robot_px"] >= 40 * 100 + 60 * 80 - 50
    assert result["cloud_px"] > 300
    x0, y0, x1, y1 = result["view_bbox"]
    assert x0 >= 115 and x1 <= 395 and y0 >= 15 and y1 <= 285


def test_missing_cloud_or_robot_is_seen():
    assert analyse(screenshot(cloud=False))["cloud_px"] == 0
    assert analyse(screenshot(robot=False))["robot_px"] < 50
    assert not analyse(np.full((100, 100, 3), 255, np.uint8))["view_found"]
