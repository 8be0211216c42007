"""Kinematics of the project's Baxter URDF: FK against Rethink's test vectors, IK semantics."""
import math

import numpy as np
import pytest

from eyeinhand.geometry import quat_to_matrix
from eyeinhand.sim.description import URDF_PATH, generate
from eyeinhand.sim.kinematics import RESULT_INVALID, SEED_CURRENT, SEED_USER, Kinematics

# Pose of a link in `base` (position m, quaternion xyzw) for Baxter's named configurations, from
# Rethink's baxter.urdf (baxter_common 1.2.0), as tabled in the reference material's FK test vectors.
CONFIGS = {
    "zero": [0, 0, 0, 0, 0, 0, 0],
    "neutral": [0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0],
    "untuck": [0.08, -1.0, 1.19, 1.94, -0.67, 1.03, 0.50],
    "tuck": [1.0, -2.07, -3.0, 2.55, -0.0, 0.01, 0.0],
}
VECTORS = [
    ("zero", "right_hand", (0.797462, -0.992465, 0.320976), (0.270599, 0.653281, -0.270599, 0.653281)),
    ("zero", "right_gripper", (0.815139, -1.010142, 0.320976), (0.270599, 0.653281, -0.270599, 0.653281)),
    ("neutral", "right_hand", (0.63393, -0.82893, 0.21935), (0.38210, 0.92246, -0.02119, 0.05115)),
    ("neutral", "right_gripper", (0.63588, -0.83088, 0.19451), (0.38210, 0.92246, -0.02119, 0.05115)),
    ("untuck", "right_hand", (0.57124, -0.18079, 0.27115), (-0.14077, 0.98964, -0.01165, 0.02550)),
    ("untuck", "right_gripper", (0.57258, -0.18119, 0.24619), (-0.14077, 0.98964, -0.01165, 0.02550)),
    ("untuck", "right_hand_camera", (0.53204, -0.18019, 0.25365), (-0.79932, 0.60025, -0.02627, 0.00979)),
    ("tuck", "right_hand", (-0.12538, -0.35744, 0.08642), (0.98442, 0.16704, -0.03695, 0.04058)),
    ("tuck", "right_gripper", (-0.12687, -0.35974, 0.06157), (0.98442, 0.16704, -0.03695, 0.04058)),
]


@pytest.fixture(scope="module")
def kin():
    return Kinematics.from_urdf()


def test_committed_urdf_is_the_generated_one():
    assert URDF_PATH.read_text() == generate(), "run: python -m eyeinhand.sim.description > urdf/baxter.urdf"


@pytest.mark.parametrize("config, link, position, quaternion", VECTORS)
def test_fk_matches_reference_vectors(kin, config, link, position, quaternion):
    p, q = kin.fk(CONFIGS[config], link)
    assert np.linalg.norm(p - np.array(position)) < 1e-3  # the brief: within 1 mm (we get ~1e-5)
    assert np.linalg.norm(p - np.array(position)) < 2e-5
    rot_err = quat_to_matrix(q).T @ quat_to_matrix(quaternion)
    assert math.acos(min(1.0, (np.trace(rot_err) - 1) / 2)) < 1e-4


def test_camera_optical_frame_looks_along_the_tool_axis(kin):
    for q in CONFIGS.values():
        grip = kin.transform(q, "right_gripper")
        cam = kin.transform(q, "eih_camera_optical")
        np.testing.assert_allclose(cam[:3, 2], grip[:3, 2], atol=1e-9)        # z forward = tool axis
        np.testing.assert_allclose(cam[:3, 1], grip[:3, 0], atol=1e-9)        # image down = gripper x
        offset = grip[:3, :3].T @ (cam[:3, 3] - grip[:3, 3])
        assert offset[0] < -0.02 and abs(offset[1]) < 1e-9                    # on top of the TCP (-x)


def test_jacobian_matches_finite_differences(kin):
    q = np.array(CONFIGS["untuck"])
    jac = kin.jacobian(q)
    eps = 1e-6
    for i in range(7):
        dq = np.zeros(7)
        dq[i] = eps
        dp = (kin.fk(q + dq)[0] - kin.fk(q - dq)[0]) / (2 * eps)
        np.testing.assert_allclose(jac[:3, i], dp, atol=1e-6)


def test_rethink_example_pose_is_reachable(kin):
    res = kin.ik((0.657, -0.853, 0.039), (0.367, 0.886, -0.109, 0.262), current=np.zeros(7))
    assert res.valid and res.result_type != RESULT_INVALID
    assert res.position_error_m <= 1e-3 and kin.within_limits(res.q)


def test_ik_round_trips_on_random_reachable_poses(kin):
    rng = np.random.default_rng(42)
    start = np.array(CONFIGS["neutral"])
    for _ in range(12):
        q = rng.uniform(kin.lower, kin.upper)
        p, quat = kin.fk(q)
        res = kin.ik(p, quat, current=start)
        assert res.valid, res.reason
        p2, quat2 = kin.fk(res.q)
        assert np.linalg.norm(p2 - p) <= 1e-3
        assert kin.within_limits(res.q)
        rot_err = quat_to_matrix(quat2).T @ quat_to_matrix(quat)
        assert math.acos(min(1.0, (np.trace(rot_err) - 1) / 2)) <= kin.orientation_tolerance_rad


@pytest.mark.parametrize("position", [(1.6, -0.5, 0.2), (0.0, -0.3, 2.0), (1.10, -0.50, 0.20)])
def test_unreachable_poses_are_invalid(kin, position):
    res = kin.ik(position, (0.0, 0.7071068, 0.0, 0.7071068), current=np.zeros(7))
    assert not res.valid and res.result_type == RESULT_INVALID and res.q is None


@pytest.mark.parametrize("quaternion", [(0, 0, 0, 0), (0, 0.9, 0, 0.9), (float("nan"), 0, 0, 1)])
def test_bad_quaternions_are_invalid(kin, quaternion):
    res = kin.ik((0.657, -0.853, 0.039), quaternion, current=np.zeros(7))
    assert not res.valid and res.result_type == RESULT_INVALID and "quaternion" in res.reason


def test_seed_types_are_reported(kin):
    target_q = np.array(CONFIGS["untuck"])
    p, quat = kin.fk(target_q)
    assert kin.ik(p, quat, user_seed=target_q, current=np.zeros(7)).result_type == SEED_USER
    assert kin.ik(p, quat, current=target_q).result_type == SEED_CURRENT


# --- reachable shell, budget, batched seeds -------------------------------------------------------------
@pytest.mark.parametrize("link", ["right_gripper", "eih_camera_optical"])
def test_reach_shell_never_rejects_a_reachable_pose(kin, link):
    rng = np.random.default_rng(11)
    for _ in range(3000):
        t = kin.transform(rng.uniform(kin.lower, kin.upper), link)
        assert kin.outside_reach(t[:3, 3], t[:3, :3], link) is None
    # also at full stretch (s1 through w1 in line), where the shell is tightest
    for _ in range(300):
        q = rng.uniform(kin.lower, kin.upper)
        q[3] = q[5] = 0.0
        t = kin.transform(q, link)
        assert kin.outside_reach(t[:3, 3], t[:3, :3], link) is None


def test_reach_shell_is_tight_at_full_stretch(kin):
    """1 cm beyond the straight arm along its own direction is outside the shell."""
    q = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    t = kin.transform(q)
    shoulder = kin.transform(q, "right_lower_shoulder")[:3, 3]
    out = t[:3, 3] + 0.01 * (t[:3, 3] - shoulder) / np.linalg.norm(t[:3, 3] - shoulder)
    assert kin.outside_reach(out, t[:3, :3]) is not None


@pytest.mark.parametrize("position", [(1.6, -0.5, 0.2), (0.0, -0.3, 2.0), (1.10, -0.50, 0.20), (-1.0, -1.0, 0.3)])
def test_far_poses_are_rejected_without_solving(kin, position, monkeypatch):
    monkeypatch.setattr(kin, "_solve", lambda *a, **k: pytest.fail("a pose outside the shell was solved"))
    res = kin.ik(position, (0.0, 0.7071068, 0.0, 0.7071068), current=np.zeros(7))
    assert not res.valid and res.result_type == RESULT_INVALID and "outside the arm's reach" in res.reason


def test_budget_ends_a_solve_as_invalid(kin):
    # inside the shell but beyond the joint limits: every seed runs until it is stuck, unless the budget ends it
    position, quaternion = (0.1, -0.3, 0.25), (0.0, 0.7071068, 0.0, 0.7071068)
    assert kin.outside_reach(position, quat_to_matrix(quaternion)) is None
    res = kin.ik(position, quaternion, current=np.zeros(7), budget_s=1e-4)
    assert not res.valid and res.result_type == RESULT_INVALID and "budget" in res.reason
    assert "budget" not in kin.ik(position, quaternion, current=np.zeros(7)).reason


def test_batched_seeds_answer_as_if_tried_in_turn(kin):
    """SEED_AUTO's answer is the first seed in order that alone gives a valid solution."""
    rng = np.random.default_rng(5)
    for _ in range(6):
        p, quat = kin.fk(rng.uniform(kin.lower, kin.upper))
        rot = quat_to_matrix(quat)
        seeds = kin.fallback_seeds(12)
        alone = [kin._solve(p, rot, [(3, s)], "right_gripper", None) for s in seeds]
        first = next((r for r in alone if r.valid), None)
        together = kin.ik(p, quat, seed_mode=3)
        if first is None:
            assert not together.valid
        else:
            assert together.valid
            np.testing.assert_allclose(together.q, first.q, atol=1e-12)


# the left arm (the IK service of /ExternalTools/left): Rethink's FK vectors for left_gripper, then IK round trips
LEFT_VECTORS = [
    ([0, 0, 0, 0, 0, 0, 0], (0.815139, 1.010142, 0.320976), (-0.270599, 0.653281, 0.270599, 0.653281)),
    ([0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0], (0.635883, 0.830885, 0.194505),
     (-0.382097, 0.922462, 0.021189, 0.051155)),
    ([-0.08, -1.0, -1.19, 1.94, 0.67, 1.03, -0.5], (0.572579, 0.181186, 0.246192),
     (0.14077, 0.989645, 0.011654, 0.025497)),
]


@pytest.fixture(scope="module")
def left():
    return Kinematics.from_urdf(joints=[f"left_{j}" for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")])


@pytest.mark.parametrize("q, position, quaternion", LEFT_VECTORS)
def test_left_fk_matches_reference_vectors(left, q, position, quaternion):
    p, quat = left.fk(q, "left_gripper")
    np.testing.assert_allclose(p, position, atol=1e-5)
    sign = 1.0 if float(np.dot(quat, quaternion)) >= 0 else -1.0
    np.testing.assert_allclose(sign * np.asarray(quat), quaternion, atol=2e-6)     # 6 decimals tabled


def test_left_ik_round_trips_on_random_reachable_poses(left):
    rng = np.random.default_rng(7)
    parked = np.array(LEFT_VECTORS[2][0])
    for _ in range(12):
        q = rng.uniform(left.lower, left.upper)
        p, quat = left.fk(q, "left_gripper")
        res = left.ik(p, quat, current=parked, link="left_gripper")
        assert res.valid, res.reason
        p2, quat2 = left.fk(res.q, "left_gripper")
        assert np.linalg.norm(p2 - p) <= 1e-3 and left.within_limits(res.q)
        rot_err = quat_to_matrix(quat2).T @ quat_to_matrix(quat)
        assert math.acos(min(1.0, (np.trace(rot_err) - 1) / 2)) <= left.orientation_tolerance_rad


def test_left_ik_mirrors_the_right(kin, left):
    """Rethink's right-arm example pose mirrored in y (x, -y, z; quaternion -x, y, -z, w) is reachable by
    the left arm, with the mirrored angles (s0, e0, w0, w2 negated) a solution."""
    res = left.ik((0.657, 0.853, 0.039), (-0.367, 0.886, 0.109, 0.262), current=np.zeros(7), link="left_gripper")
    assert res.valid, res.reason
    right = kin.fk(res.q * np.array([-1, 1, -1, 1, -1, 1, -1]))[0]
    np.testing.assert_allclose(right, (0.657, -0.853, 0.039), atol=1e-3)
    far = left.ik((1.6, 0.5, 0.2), (0.0, 0.7071068, 0.0, 0.7071068), current=np.zeros(7), link="left_gripper")
    assert not far.valid and far.result_type == RESULT_INVALID


def test_an_unreachable_pose_inside_the_reach_shell_gives_up_on_stuck_seeds(kin, monkeypatch):
    """Poses the shell does not reject but no joint angles reach: every seed stops once its error stops
    falling, long before the 150-iteration cap of each batch (the old rule ran 5 of 12 seeds to the cap)."""
    calls = []
    forward = kin._batch_forward
    monkeypatch.setattr(kin, "_batch_forward", lambda qs, link: calls.append(len(qs)) or forward(qs, link))
    untuck = np.array([0.08, -1.0, 1.19, 1.94, -0.67, 1.03, 0.5])
    for k in range(5):
        calls.clear()
        position = (0.12 + 0.02 * k, -0.3, 0.25)
        assert kin.outside_reach(np.array(position), quat_to_matrix((0.0, 0.7071068, 0.0, 0.7071068)),
                                 "right_gripper") is None
        res = kin.ik(position, (0.0, 0.7071068, 0.0, 0.7071068), current=untuck)
        assert not res.valid and "not reachable within joint limits" in res.reason
        assert len(calls) < 120, f"{len(calls)} batch iterations for {position}"
