"""The monocular two-view start (eyeinhand.slam.bootstrap) on exactly rendered textured planes."""
import numpy as np

from eyeinhand.camera.model import PinholeCamera
from eyeinhand.geometry import invert, se3_exp
from eyeinhand.slam.bootstrap import TwoViewInitialiser
from eyeinhand.slam.evaluate import slam_defaults
from eyeinhand.slam.synthetic import PlaneScene
from eyeinhand.slam.system import SlamSystem

CAMERA = PinholeCamera(640, 480, 517.0, 517.0, 320.0, 240.0).scaled(320, 240)
SCENE = PlaneScene.two_planes(seed=5, texel_scale=2.5)


def scan(i):
    """Camera-to-world pose of frame i: 2 mm per frame sideways, a little up and forward, a slow yaw."""
    return se3_exp(np.array([0.002 * i, -0.0005 * i, 0.0003 * i, 0.0, 0.0015 * i, 0.0]))


def run(initialiser, poses):
    for i, pose in enumerate(poses):
        grey, _ = SCENE.render(CAMERA, pose)
        solved = initialiser.add(grey)
        if solved is not None:
            return i, solved
    return len(poses), None


def test_recovers_known_motion_and_structure():
    ini = TwoViewInitialiser(CAMERA, min_flow_px=10.0, max_frames=40)
    poses = [scan(i) for i in range(40)]
    n, solved = run(ini, poses)
    assert solved is not None, ini.reason
    assert len(solved.poses_fk) == n + 1 and np.allclose(solved.poses_fk[0], np.eye(4))
    truth = [invert(p) @ poses[0] for p in poses[:n + 1]]          # first frame -> frame i
    scale = np.linalg.norm(truth[-1][:3, 3]) / np.linalg.norm(solved.poses_fk[-1][:3, 3])
    for est, gt in zip(solved.poses_fk[1:], truth[1:]):
        d_rot = est[:3, :3] @ gt[:3, :3].T
        assert np.degrees(np.arccos(np.clip((np.trace(d_rot) - 1) / 2, -1, 1))) < 0.1
        assert np.linalg.norm(est[:3, 3] * scale - gt[:3, 3]) < 0.05 * np.linalg.norm(gt[:3, 3]) + 1e-4
    # structure: the median depth is the unit, and depths are the truth's up to that one scale
    z = solved.points[:, 2]
    assert abs(np.median(z) - 1.0) < 1e-6
    _, depth = SCENE.render(CAMERA, poses[0])
    u = np.rint(CAMERA.fx * solved.points[:, 0] / z + CAMERA.cx).astype(int)
    v = np.rint(CAMERA.fy * solved.points[:, 1] / z + CAMERA.cy).astype(int)
    gt_z = depth[v, u]
    assert np.median(np.abs(z * scale - gt_z) / gt_z) < 0.02
    assert solved.rms_px < 0.5 and solved.parallax_deg > 1.0


def test_pure_rotation_is_never_accepted_and_retries_only_as_the_flow_grows():
    ini = TwoViewInitialiser(CAMERA, min_flow_px=5.0, max_frames=15)
    flows, solve = [], ini._solve

    def counted():  # the median flow at each solve
        flows.append(float(np.median(np.linalg.norm(ini.tracks[-1] - ini.tracks[0], axis=1))))
        return solve()

    ini._solve = counted
    poses = [se3_exp(np.array([0.0, 0.0, 0.0, 0.0, 0.004 * i, 0.0])) for i in range(15)]  # pan, no translation
    _, solved = run(ini, poses)
    assert solved is None and ini.exhausted
    assert "parallax" in ini.reason or "fit" in ini.reason or "bundle" in ini.reason
    assert len(flows) >= 2 and all(b >= 1.2 * a for a, b in zip(flows, flows[1:])), flows


def test_slam_waits_then_starts_and_survives_textureless_frames():
    slam = SlamSystem(slam_defaults("monocular", {"initMinFlowPx": 10.0}), CAMERA)
    flat = np.full((240, 320), 90, np.uint8)
    for i in range(3):                                          # nothing to track: still initialising
        result = slam.process(flat, 0.05 * i)
        assert result.pose_wc is None and result.stats.get("initialising") and result.info and not result.message
    started = None
    for i in range(40):
        grey, _ = SCENE.render(CAMERA, scan(i))
        result = slam.process(grey, 0.2 + 0.05 * i)
        if result.pose_wc is not None:
            started = i
            break
        assert result.keyframe is None and "initialising" in result.info and not result.message
    assert started is not None and result.new_keyframe and result.tracking_ok
    assert result.stats["init_frames"] == started + 1 and np.isfinite(result.pose_wc).all()
    depth = result.keyframe.depth                               # mapped from the buffered frames, not random:
    assert np.mean(depth.valid & (depth.support > 0)) > 0.2 and not depth.unobserved.any()
    grey, _ = SCENE.render(CAMERA, scan(started + 1))
    assert slam.process(grey, 10.0).tracking_ok                  # and tracking goes on from there


def test_falls_back_to_random_start_after_max_frames():
    slam = SlamSystem(slam_defaults("monocular", {"initMaxFrames": 4}), CAMERA)
    grey, _ = SCENE.render(CAMERA, np.eye(4))
    results = [slam.process(grey, 0.05 * i) for i in range(5)]  # a static camera: no parallax ever
    assert all(r.pose_wc is None for r in results[:3])
    last = results[3]
    assert last.pose_wc is not None and last.new_keyframe and "random depth" in last.message
    assert slam.process(grey, 1.0).tracking_ok


def test_lost_tracking_starts_a_new_two_view_map_at_the_last_pose():
    slam = SlamSystem(slam_defaults("monocular", {"initMinFlowPx": 10.0}), CAMERA)
    i = 0
    while slam.current is None:                                 # the first map
        slam.process(SCENE.render(CAMERA, scan(i))[0], 0.05 * i)
        i += 1
    last = slam.process(SCENE.render(CAMERA, scan(i))[0], 0.05 * i)
    assert last.tracking_ok
    scale = slam.current.cam_to_world.scale
    other = PlaneScene.fronto_parallel(seed=9)
    messages = []
    for k in range(slam.p["lost_reinit_frames"]):               # another scene: lost, then a new start
        result = slam.process(other.render(CAMERA, np.eye(4))[0], 10.0 + 0.05 * k)
        assert result.pose_wc is None
        messages.append(result.message)
    assert "re-initialising" in messages[-1] and slam.init is not None
    for k in range(1, 40):                                      # the new scene, moving: a new map
        result = slam.process(other.render(CAMERA, scan(k))[0], 11.0 + 0.05 * k)
        if result.pose_wc is not None:
            break
    assert result.tracking_ok and result.new_keyframe and np.isfinite(result.pose_wc).all()
    anchor = slam.current.cam_to_world                          # anchored where tracking was last known
    assert np.allclose(anchor.translation, last.pose_wc[:3, 3]) and np.isclose(anchor.scale, scale)
