"""Kinematic keyframe poses stay exact over many keyframes (regression: they overflowed in a live harvest cycle).

Each kinematic keyframe's pose used to be composed as old @ inv(pose_fk) with pose_fk = inv(pose_wc) @ old,
i.e. R_new = R_old R_old^T R_f: rounding in R_old's orthonormality doubled with every keyframe and after
~55 keyframes the positions overflowed to inf (make rviz-snapshot: slam_bridge dropped every keyframe).
"""
import numpy as np

from eyeinhand.camera.model import PinholeCamera
from eyeinhand.geometry import se3_exp
from eyeinhand.slam.evaluate import slam_defaults
from eyeinhand.slam.synthetic import PlaneScene
from eyeinhand.slam.system import SlamSystem

CAMERA = PinholeCamera(640, 480, 517.0, 517.0, 320.0, 240.0).scaled(160, 120)


def orbit(n):
    """A camera arcing sideways with yaw and roll, ~1 cm and ~0.6 degrees per frame."""
    return [se3_exp(np.array([0.01 * np.sin(0.2 * i), 0.002 * i, 0.0, 0.002 * i, 0.01 * np.sin(0.2 * i), 0.003 * i]))
            for i in range(n)]


def test_kinematic_keyframe_poses_stay_exact_over_many_keyframes():
    params = dict(slam_defaults("kinematic"), width=160, height=120, KFDistWeight=100.0)  # a keyframe every frame
    slam = SlamSystem(params, CAMERA)
    scene = PlaneScene.two_planes(seed=3, texel_scale=2.5)
    n_keyframes = 0
    for i, pose in enumerate(orbit(160)):
        grey, _ = scene.render(CAMERA, pose)
        res = slam.process(np.dstack([grey] * 3).astype(np.uint8), 0.05 * i, pose)
        n_keyframes += res.new_keyframe
        kf = slam.current.cam_to_world
        assert np.isfinite(kf.rotation).all() and np.isfinite(kf.translation).all() and np.isfinite(kf.scale)
        assert np.abs(kf.rotation @ kf.rotation.T - np.eye(3)).max() < 1e-12, f"frame {i}"
        assert np.isfinite(res.pose_wc).all() and np.allclose(res.pose_wc, pose, atol=1e-9), f"frame {i}"
        assert np.isfinite(kf.to_lsd()).all()
    assert n_keyframes >= 70
