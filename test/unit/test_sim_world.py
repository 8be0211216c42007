"""The pybullet world: occlusion from two viewpoints, camera geometry, colours for the CIELab detector,
joint commands and their bad inputs, the command timeout, timed events and stem contact."""
import numpy as np
import pytest

from eyeinhand.detection.colour import lab_a_reference
from eyeinhand.errors import InputError
from eyeinhand.sim import Scene, Simulator
from eyeinhand.sim.description import RIGHT_ARM_JOINTS
from eyeinhand.sim.experiment import look_at

FRUIT = np.array([1.0, -0.5, 0.2])
SCENE = {
    "name": "known",
    "seed": 5,
    "plant": {"position": [1.07, -0.5, -0.92]},
    "fruits": [{"position": FRUIT.tolist(), "diameter_m": 0.09, "target": True, "peduncle": False}],
    # one leaf right in front of the fruit as seen from -x (the robot's side), none elsewhere
    "leaves": {"count": 0, "occluders": [{"fruit": 0, "bearing_deg": 180, "distance_m": 0.07,
                                          "length_m": 0.2, "width_m": 0.14}]},
    "backdrop": False,
    "camera": {"noise_std": 0.0},
    "events": [{"type": "push_fruit", "offset_m": [0.0, 0.04, 0.0], "after_state": "VisualServo",
                "delay_s": 0.5, "duration_s": 0.2}],
}


@pytest.fixture(scope="module")
def sim():
    s = Simulator(Scene.from_dict(SCENE))
    yield s
    s.close()


def test_occlusion_depends_on_the_viewpoint(sim):
    front = look_at(FRUIT + [-0.4, 0.0, 0.0], FRUIT)      # through the leaf
    side = look_at(FRUIT + [0.0, 0.4, 0.0], FRUIT)        # from +y: nothing in between
    hidden, in_view_front = sim.visible_fraction(front)
    visible, in_view_side = sim.visible_fraction(side)
    assert in_view_front and in_view_side
    assert hidden < 0.1, hidden
    assert visible > 0.9, visible
    away = look_at(FRUIT + [0.0, 0.4, 0.0], FRUIT + [0.0, 0.8, 0.0])  # looking away from the fruit
    assert sim.visible_fraction(away) == (0.0, False)


def test_the_ground_truth_mask_samples_the_cameras_own_rays(sim):
    """The mask camera sees the rays of every k-th camera pixel: its render equals the subsampled full mask, and
    the visible fraction counted on it is the full-resolution one."""
    view = look_at(FRUIT + [-0.2, 0.3, 0.03], FRUIT)     # fruit partly hidden by the leaf
    k, offset = sim.mask_step, sim.mask_step // 2
    assert k > 1 and (sim.mask_camera.width, sim.mask_camera.height) == (640 // k, 480 // k)
    _, _, full = sim.renderer.render(view, sim.camera)
    _, _, small = sim.renderer.render(view, sim.mask_camera)
    sampled = full[offset::k, offset::k]
    assert sampled.shape == small.shape
    fruit = sim.world.fruit_bodies[0]
    assert np.count_nonzero((sampled == fruit) != (small == fruit)) <= 0.01 * np.count_nonzero(sampled == fruit)
    fraction, in_view = sim.visible_fraction(view)
    exact, _ = sim.renderer.visible_fraction(view, sim.camera, 0, full)
    assert in_view and 0.1 < exact < 0.9 and abs(fraction - exact) < 0.03, (fraction, exact)


def test_camera_geometry_matches_the_pinhole_model(sim):
    side = look_at(FRUIT + [0.0, 0.4, 0.0], FRUIT)
    rgb, depth = sim.render_from(side)
    assert rgb.shape == (480, 640, 3) and rgb.dtype == np.uint8
    assert depth.shape == (480, 640) and depth.dtype == np.float32
    seg = sim._last_seg[1] == sim.world.fruit_bodies[0]
    rows, cols = np.nonzero(seg)
    cam = sim.camera
    u, v = cam.project((np.linalg.inv(side) @ np.append(FRUIT, 1.0))[:3])[0]
    assert abs(cols.mean() - u) < 3 and abs(rows.mean() - v) < 8  # the pepper's dimple shifts it down a bit
    width_px = cols.max() - cols.min()
    assert abs(width_px - cam.fx * 0.09 / 0.4) < 0.15 * cam.fx * 0.09 / 0.4
    assert abs(depth[int(v), int(u)] - (0.4 - 0.045)) < 0.015
    assert np.isinf(depth[0, 0])  # sky


def test_colours_suit_the_papers_cielab_detector(sim):
    view = look_at(FRUIT + [-0.2, 0.3, 0.03], FRUIT)     # fruit partly visible next to the leaf
    rgb, _ = sim.render_from(view)
    seg = sim._last_seg[1]
    a = lab_a_reference(rgb)
    selected = (a >= 25) & (a <= 70)
    fruit = seg == sim.world.fruit_bodies[0]
    leaves = np.isin(seg, sim.world.leaf_bodies)
    assert fruit.sum() > 500 and leaves.sum() > 500
    assert selected[fruit].mean() > 0.95
    assert selected[leaves].mean() < 0.01
    assert selected[~fruit].mean() < 0.001


def test_exposure_and_noise(sim):
    view = look_at(FRUIT + [0.0, 0.4, 0.0], FRUIT)
    base, _ = sim.render_from(view)
    sim.exposure_ms, sim.noise_std = 100.0, 0.05
    try:
        bright, _ = sim.render_from(view)
    finally:
        sim.exposure_ms, sim.noise_std = 50.0, 0.0
    mid = (base > 20) & (base < 100)
    assert abs(np.median(bright[mid].astype(float) / base[mid]) - 2.0) < 0.15
    diff = bright[mid].astype(float) - 2 * base[mid]
    assert 0.03 * 255 < diff.std() < 0.07 * 255


def test_position_command_moves_and_bad_commands_change_nothing(sim):
    sim.reset_joints([0.08, -1.0, 1.19, 1.94, -0.67, 1.03, 0.5])
    before = sim.joint_positions()
    for names, values, words in [
        (["right_s0"], [float("nan")], "non-finite"),
        (["right_s0", "right_s1"], [0.1], "2 joint names but 1"),
        (["torso_t9"], [0.1], "not on this arm: 'torso_t9'"),
        (["right_s0", "left_s0"], [0.3, 0.0], "not on this arm: 'left_s0'"),
        (["right_s0", "right_e1", "right_s0"], [0.3, 0.5, 0.4], "more than once: right_s0"),
        ([], [], "empty"),
    ]:
        with pytest.raises(InputError, match=words):
            sim.command("position", names, values)
    notices = sim.command("position", ["right_s0", "right_e1"], [0.3, 9.0])
    assert [n.cause for n in notices] == ["target clamped"] and "right_e1 9.0000 to" in notices[0].text
    for _ in range(30):  # keep commanding at 10 Hz, as Baxter requires
        sim.command("position", ["right_s0", "right_e1"], [0.3, 9.0])
        sim.step(0.1)
    q = sim.joint_positions()
    assert abs(q[0] - 0.3) < 0.01 and abs(q[3] - sim.kin.upper[3]) < 0.01
    np.testing.assert_allclose(q[[1, 2, 4, 5, 6]], before[[1, 2, 4, 5, 6]], atol=0.01)


def test_arm_holds_after_the_command_timeout(sim):
    sim.reset_joints([0.08, -1.0, 1.19, 1.94, -0.67, 1.03, 0.5])
    sim.command("position", ["right_s0"], [1.0])   # one command only
    for _ in range(100):
        sim.step(0.01)
    q = sim.joint_positions()[0]
    assert 0.08 + 0.06 < q < 0.08 + 0.14, q        # moved for ~0.2 s at 0.45 rad/s, then held
    for _ in range(100):
        sim.step(0.01)
    assert abs(sim.joint_positions()[0] - q) < 0.02


def test_disabled_robot_ignores_commands(sim):
    sim.set_enabled(False)
    try:
        with pytest.raises(InputError, match="disabled"):
            sim.set_joint_targets({"right_s0": 0.2})
    finally:
        sim.set_enabled(True)


def test_push_event_starts_after_the_state(sim):
    start = sim.fruit_position().copy()
    sim.step(1.0)
    np.testing.assert_allclose(sim.fruit_position(), start)   # VisualServo not entered yet
    sim.notify_state("VisualServo")
    sim.step(0.4)
    np.testing.assert_allclose(sim.fruit_position(), start)   # still within delay_s
    for _ in range(40):
        sim.step(0.01)
    np.testing.assert_allclose(sim.fruit_position(), start + [0.0, 0.04, 0.0], atol=1e-9)
    gt = sim.ground_truth()
    np.testing.assert_allclose(gt.fruit_centre, start + [0.0, 0.04, 0.0], atol=1e-9)


def test_ik_through_the_simulator(sim):
    res = sim.ik((1.0, -0.5, -0.1), (0.0, 1.0, 0.0, 0.0))  # gripper pointing down, 1 m out: unreachable
    assert not res.valid
    p, q = sim.fk()
    res = sim.ik(p + [0.02, 0.0, 0.0], q)
    assert sim.ik(sim.link_pose("right_gripper")).valid  # a 4x4 pose works too
    assert res.valid and np.linalg.norm(sim.fk(res.q)[0] - p - [0.02, 0.0, 0.0]) <= 1e-3
    assert set(sim.joint_state()[0]) >= set(RIGHT_ARM_JOINTS)


def test_stem_contact():
    scene = {**SCENE, "plant": {"position": [0.80, -0.5, -0.92]}, "events": [],
             "fruits": [{"position": [0.74, -0.5, 0.25], "target": True}]}
    s = Simulator(Scene.from_dict(scene))
    try:
        assert not s.stem_contact()
        res = s.ik((0.84, -0.5, 0.2), (0.0, 0.7071068, 0.0, 0.7071068))  # the hand right at the pole
        assert res.valid
        s.reset_joints(res.q)
        assert s.stem_contact() and s.ground_truth().stem_contact
    finally:
        s.close()


def test_principal_point_is_where_camera_info_says():
    """The renderer's pixel centres sit at integer (u, v) as in camera_info: a fruit symmetric about the optical
    axis images centred on cx (and, with the camera rolled 90 degrees, on cy), not half a pixel off."""
    scene = {"name": "pp", "seed": 1, "plant": {"position": [1.3, -0.5, -0.92]}, "leaves": {"count": 0},
             "fruits": [{"position": FRUIT.tolist(), "diameter_m": 0.06, "height_m": 0.06, "lobes": 0,
                         "target": True, "peduncle": False}], "backdrop": False, "camera": {"noise_std": 0.0}}
    s = Simulator(Scene.from_dict(scene))
    try:
        pose = look_at(FRUIT + [-0.4, 0.0, 0.0], FRUIT)
        roll = np.eye(4)
        roll[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]  # image x along the fruit's vertical axis
        centres = []
        for view in (pose, pose @ roll):
            s.render_from(view)
            rows, cols = np.nonzero(s._last_seg[1] == s.world.fruit_bodies[0])
            centres.append((cols.mean(), rows.mean()))
        assert abs(centres[0][0] - s.camera.cx) < 0.05   # left-right symmetric fruit
        assert abs(centres[1][1] - s.camera.cy) < 0.05   # the same symmetry, now along the image rows
    finally:
        s.close()
