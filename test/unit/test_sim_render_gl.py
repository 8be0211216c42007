"""Our OpenGL renderer (renderer: gl) against pybullet's EGL renderer, on the default scene in one world:
the same segmentation, nearly the same colours and depth, and pixels where camera_info says; and the
camera tests of test_sim_world pass with it."""
import numpy as np
import pytest
import test_sim_world as world

from eyeinhand.sim import Scene, Simulator
from eyeinhand.sim import simulator as simulator_module
from eyeinhand.sim.experiment import look_at
from eyeinhand.sim.render_gl import GLRenderer

MARKER_OPTICAL = np.array([0.12, -0.08, 0.35])  # a 5 mm ball right of and above the optical axis, 0.35 m ahead


def _front(sim):
    fruit = sim.fruit_position()
    return look_at(fruit + [-0.4, 0.0, 0.02], fruit)


@pytest.fixture(scope="module")
def both():
    """(sim rendering with pybullet's EGL plugin, our renderer on the same world, marker position in base)."""
    sim = Simulator(Scene.load(None), {"renderer": "egl", "camera_noise_std": 0.0})
    assert sim.renderer_name == "egl"
    marker = (_front(sim) @ np.append(MARKER_OPTICAL, 1.0))[:3]
    p = sim._p
    ball = p.createVisualShape(p.GEOM_SPHERE, radius=0.005, rgbaColor=[0.9, 0.9, 0.1, 1])
    sim.marker = p.createMultiBody(0, -1, ball, marker.tolist())
    gl = GLRenderer(p)
    yield sim, gl, marker
    gl.release()
    sim.close()


def _render_both(sim, gl, pose):
    cam = sim.camera
    rgb_pb, depth_pb, seg_pb = sim.renderer.render(pose, cam)
    view, proj = sim.renderer._matrices(pose, cam)
    rgb_gl, depth_gl, seg_gl = gl.render(view, proj, cam.width, cam.height, sim.renderer._light["lightDirection"])
    return (rgb_pb, depth_pb, seg_pb), (rgb_gl, depth_gl, seg_gl)


@pytest.mark.parametrize("view", ["front", "oblique", "home"])
def test_segmentation_colour_and_depth_agree_with_pybullet(both, view):
    sim, gl, _ = both
    fruit = sim.fruit_position()
    pose = {"front": _front(sim), "oblique": look_at(fruit + [-0.25, 0.25, 0.12], fruit),
            "home": sim.camera_pose()}[view]
    (rgb_pb, depth_pb, seg_pb), (rgb_gl, depth_gl, seg_gl) = _render_both(sim, gl, pose)
    assert rgb_gl.shape == (480, 640, 3) and rgb_gl.dtype == np.uint8
    assert depth_gl.shape == (480, 640) and depth_gl.dtype == np.float32 and seg_gl.dtype == np.int32
    same = seg_pb == seg_gl
    assert same.mean() >= 0.98, same.mean()
    assert len(np.unique(seg_pb)) >= 3  # a scene, not a blank frame
    target = sim.world.fruit_bodies[0]
    a, b = seg_pb == target, seg_gl == target
    if view != "home":  # the home view looks down past the plant
        assert a.sum() > 1000
        assert (a & b).sum() / (a | b).sum() >= 0.95
    # colour, mean absolute difference in grey levels: the shading model, geometry and textures are
    # pybullet's, so the images agree to a fraction of a level (measured 0.09 to 0.32; what remains is
    # pybullet's shadow map, which we leave out, and edge pixels). 1 level is 0.4 of the camera noise
    diff = np.abs(rgb_pb.astype(int) - rgb_gl.astype(int))
    assert diff.mean() <= 1.0, diff.mean()
    hit = same & np.isfinite(depth_pb)
    assert np.array_equal(np.isinf(depth_gl[same]), np.isinf(depth_pb[same]))
    assert np.median(np.abs(depth_gl[hit] - depth_pb[hit])) < 1e-3


def test_a_point_lands_where_camera_info_projects_it(both):
    sim, gl, marker = both
    pose = _front(sim)
    u, v = sim.camera.project(MARKER_OPTICAL)[0]
    assert 400 < u < 620 and 20 < v < 220  # off the principal point, so focal lengths and centre both count
    centres = []
    for _, _, seg in _render_both(sim, gl, pose):
        rows, cols = np.nonzero(seg == sim.marker)
        assert len(rows) > 100
        centres.append((cols.mean(), rows.mean()))
    for cu, cv in centres:
        assert abs(cu - u) < 0.5 and abs(cv - v) < 0.5, (cu, cv, u, v)
    assert np.hypot(centres[0][0] - centres[1][0], centres[0][1] - centres[1][1]) < 0.2


@pytest.fixture(scope="module")
def gl_params():
    """Simulators built without params render with gl (the camera tests of test_sim_world build their own)."""
    original = simulator_module.load_params
    simulator_module.load_params = lambda overrides=None: original({"renderer": "gl", **(overrides or {})})
    yield
    simulator_module.load_params = original


@pytest.fixture(scope="module")
def gl_world(gl_params):
    sim = Simulator(Scene.from_dict(world.SCENE))
    assert sim.renderer_name == "gl"
    yield sim
    sim.close()


@pytest.mark.parametrize("name", ["test_occlusion_depends_on_the_viewpoint",
                                  "test_camera_geometry_matches_the_pinhole_model",
                                  "test_colours_suit_the_papers_cielab_detector", "test_exposure_and_noise"])
def test_camera_tests_hold_with_gl(gl_world, name):
    getattr(world, name)(gl_world)
    assert gl_world.renderer._gl is not None  # the frames came from our renderer


def test_principal_point_holds_with_gl(gl_params):
    world.test_principal_point_is_where_camera_info_says()
