"""LSD-SLAM keyframe/graph layouts round-trip through the bridge's decoder; the bridge merges and moves them."""
import numpy as np
import pytest

from eyeinhand.camera.model import PinholeCamera
from eyeinhand.errors import InputError
from eyeinhand.geometry import quat_to_matrix
from eyeinhand.slam.bridge import CloudMap
from eyeinhand.slam.geometry import Sim3
from eyeinhand.slam.messages import (
    POINT_DTYPE,
    PREFILTERED_ALPHA,
    GraphData,
    ViewerFilter,
    decode_graph,
    decode_points,
    keyframe_mask,
    keyframe_points,
    make_graph,
    make_keyframe,
)

NO_FILTER = ViewerFilter(np.inf, np.inf, 0, 1)


def sample(h=12, w=16, seed=0):
    rng = np.random.default_rng(seed)
    idepth = rng.uniform(0.5, 2.0, (h, w))
    idepth[2, 3] = -1.0
    idepth[5, 7] = np.nan
    var = rng.uniform(1e-4, 1e-3, (h, w))
    grey = rng.integers(0, 256, (h, w)).astype(np.uint8)
    return idepth, var, grey


def test_keyframe_layout_round_trip():
    idepth, var, grey = sample()
    pose = Sim3(quat_to_matrix([0.1, 0.2, 0.3, 0.9]), np.array([0.5, -0.2, 1.0]), 1.7)
    data = make_keyframe(7, 12.5, pose, (20.0, 21.0, 7.5, 5.5), idepth, var, grey)
    assert len(data.pointcloud) == 12 * 16 * 12 and POINT_DTYPE.itemsize == 12
    raw = np.frombuffer(data.pointcloud, "<f4").reshape(-1, 3)
    assert raw[2 * 16 + 3, 0] == -1.0 and raw[5 * 16 + 7, 0] == -1.0  # invalid = -1, NaN too
    rec = decode_points(data)
    valid = np.isfinite(idepth) & (idepth > 0)
    assert np.allclose(rec["idepth"].reshape(12, 16)[valid], idepth[valid], rtol=1e-6)
    assert np.array_equal(rec["color"][:, 0].reshape(12, 16), grey)
    pts, g = keyframe_points(data, NO_FILTER)
    assert len(pts) == valid.sum() and np.isfinite(pts).all()
    ys, xs = np.nonzero(valid)
    z = 1.0 / idepth[ys, xs]
    expect = np.stack([(xs - 7.5) / 20.0 * z, (ys - 5.5) / 21.0 * z, z], 1)
    assert np.allclose(pts, expect, rtol=1e-5)
    assert np.array_equal(g, grey[ys, xs])
    assert np.allclose(Sim3.from_lsd(data.cam_to_world).matrix(), pose.matrix(), atol=1e-5)


def test_viewer_filter_rejects_noisy_and_unsupported_points():
    h, w = 10, 10
    idepth = np.ones((h, w))
    var = np.full((h, w), 1e-5)
    var[4, 4] = 0.5           # too uncertain
    idepth[0, 9] = 3.0        # inconsistent with its neighbours
    data = make_keyframe(1, 0.0, Sim3(np.eye(3), np.zeros(3), 1.0), (10, 10, 5, 5), idepth, var,
                         np.zeros((h, w), np.uint8))
    pts, _ = keyframe_points(data, ViewerFilter(1e-3, 1e-1, 3, 1))
    assert len(pts) == h * w - 2
    sparse, _ = keyframe_points(data, ViewerFilter(np.inf, np.inf, 0, 4))
    assert len(sparse) == 25


LSD_VIEWER = ViewerFilter(1e-3, 1e-1, 7, 1)  # config/slam_bridge.yaml defaults (LSD-SLAM's viewer)


def thinned_map(h=10, w=10):
    """A consistent plane of which a checkerboard is withheld, as the node's publish filter withholds
    unconfirmed pixels: every kept pixel has at most 4 of its 8 neighbours in the message."""
    idepth = np.full((h, w), 1.0)
    var = np.full((h, w), 1e-5)
    var[4, 4] = 0.5  # too uncertain: the variance tests still apply to prefiltered pixels
    kept = (np.add.outer(np.arange(h), np.arange(w)) % 2) == 0
    return np.where(kept, idepth, -1.0), np.where(kept, var, -1.0), kept


def test_prefiltered_keyframe_is_not_emptied_by_near_support():
    idepth, var, kept = thinned_map()
    pose, intr, grey = Sim3(np.eye(3), np.zeros(3), 1.0), (10, 10, 5, 5), np.zeros(kept.shape, np.uint8)
    data = make_keyframe(1, 0.0, pose, intr, idepth, var, grey, prefiltered=True)
    assert (decode_points(data)["color"][:, 3] == PREFILTERED_ALPHA).all()
    pts, _ = keyframe_points(data, LSD_VIEWER)
    assert len(pts) == kept.sum() - 1  # all kept pixels but the uncertain one (before the fix: 0)
    assert keyframe_mask(idepth, var, 1.0, LSD_VIEWER, prefiltered=True).sum() == kept.sum() - 1
    # LSD-SLAM's semantics for unfiltered messages: the same sparse map loses every point to near support
    plain = make_keyframe(1, 0.0, pose, intr, idepth, var, grey)
    assert (decode_points(plain)["color"][:, 3] == 255).all()
    assert len(keyframe_points(plain, LSD_VIEWER)[0]) == 0


def test_graph_round_trip_and_bridge_retransforms_on_update():
    frames = [(0, Sim3(np.eye(3), np.zeros(3), 1.0)), (3, Sim3(quat_to_matrix([0, 0, 0.2, 1]), np.ones(3), 2.0))]
    graph = make_graph(frames, [(0, 3, 0.25)])
    poses, constraints = decode_graph(graph)
    assert set(poses) == {0, 3} and np.isclose(np.linalg.norm(poses[3][:4]), 2.0, rtol=1e-6)
    assert constraints[0]["from"] == 0 and constraints[0]["to"] == 3 and np.isclose(constraints[0]["err"], 0.25)
    idepth, var, grey = sample()
    cmap = CloudMap(NO_FILTER, max_points=10_000)
    cmap.add_keyframe(make_keyframe(3, 1.0, Sim3(np.eye(3), np.zeros(3), 1.0), (20, 21, 7.5, 5.5), idepth, var, grey))
    before, _ = cmap.cloud()
    assert cmap.update_graph(graph) == 1
    after, _ = cmap.cloud()
    assert np.allclose(after, frames[1][1].apply(before.astype(float)), atol=1e-4)
    assert cmap.update_graph(graph) == 0


def test_malformed_messages_raise_input_error():
    idepth, var, grey = sample()
    data = make_keyframe(1, 0.0, Sim3(np.eye(3), np.zeros(3), 1.0), (20, 21, 7.5, 5.5), idepth, var, grey)
    data.pointcloud = data.pointcloud[:-12]
    with pytest.raises(InputError):
        decode_points(data)
    with pytest.raises(InputError):
        decode_graph(GraphData(2, b"\x00" * 32, 0, b""))


def test_fruit_depth_takes_the_front_cluster_in_the_mask():
    cam = PinholeCamera(64, 48, 50.0, 50.0, 31.5, 23.5)
    h, w = 48, 64
    idepth = np.full((h, w), 1.0 / 1.2)         # background wall at 1.2 m
    idepth[16:32, 24:40] = 1.0 / 0.4            # the fruit at 0.4 m
    cmap = CloudMap(ViewerFilter(np.inf, np.inf, 0, 1), 100_000)
    cmap.add_keyframe(make_keyframe(0, 0.0, Sim3(np.eye(3), np.zeros(3), 1.0), (50, 50, 31.5, 23.5), idepth,
                                    np.full((h, w), 1e-4), np.zeros((h, w), np.uint8)))
    mask = np.zeros((h, w), bool)
    mask[14:34, 22:42] = True                   # a mask a little larger than the fruit
    result = cmap.fruit_depth(mask, cam, np.eye(4))
    assert result is not None and abs(result.point_cam[2] - 0.4) < 1e-6
    assert abs(result.point_cam[0] - 0.4 * (31.5 - 31.5) / 50) < 0.01
    assert cmap.fruit_depth(np.zeros((h, w), bool), cam, np.eye(4)) is None
