"""The project's own meshless Baxter description (URDF with primitive shapes), generated from a table.

The kinematic numbers (joint origins, axes, limits, velocity limits, link masses and centres of mass)
are Rethink's published facts about Baxter (baxter_common, release 1.2.0; the ``baxter.urdf`` variant
whose endpoint ``<side>_gripper`` sits 0.025 m beyond the wrist flange ``<side>_hand``). The geometry
is our own: cylinders, boxes and spheres sized after Rethink's collision primitives and mesh bounding
boxes; inertias are those of the primitives with the published masses.

On top of Rethink's tree the right hand carries the paper's camera "on top of the tool centre point,
looking along the tool axis" (Barth et al. 2016, section 2.2):

* ``eih_camera_link`` (REP 103 body frame: x forward along the tool axis, z up) fixed to
  ``right_gripper`` at ``CAMERA_OFFSET_M`` (above the tool axis: the gripper's -x is "up" in the
  paper's forward-facing poses);
* ``eih_camera_optical`` (REP 103 optical frame: z forward, x right, y down), which equals
  ``right_gripper`` rotated -90 degrees about z, as in the authors' 2015 launch file.

``urdf/baxter.urdf`` is the output of ``python -m eyeinhand.sim.description > urdf/baxter.urdf``;
a unit test checks that the committed file is up to date.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

from eyeinhand.config import PACKAGE_ROOT

URDF_PATH = PACKAGE_ROOT / "urdf" / "baxter.urdf"
HALF_PI = 1.57079632679

#: position of eih_camera_link in right_gripper (m): 0.05 m above the tool axis, at the TCP plane.
CAMERA_OFFSET_M = (-0.05, 0.0, 0.0)
#: the right arm's joint names in Baxter's order (Limb.joint_names()).
RIGHT_ARM_JOINTS = ("right_s0", "right_s1", "right_e0", "right_e1", "right_w0", "right_w1", "right_w2")
LEFT_ARM_JOINTS = tuple(n.replace("right_", "left_") for n in RIGHT_ARM_JOINTS)

RED = (0.72, 0.08, 0.08, 1.0)
DARK = (0.15, 0.15, 0.16, 1.0)
GREY = (0.55, 0.55, 0.57, 1.0)


@dataclass(frozen=True)
class ArmJoint:
    """One revolute arm joint and its child link (numbers of the right arm)."""

    suffix: str
    parent: str
    child: str
    xyz: tuple
    rpy: tuple
    lower: float
    upper: float
    velocity: float
    effort: float
    mass: float
    com: tuple
    # primitive for visual + collision of the child link: (radius, length, z offset of its centre)
    cylinder: tuple | None


# Rethink's right-arm chain (base -> right_hand); the left arm is its mirror through the x-z plane.
ARM = (
    ArmJoint("s0", "arm_mount", "upper_shoulder", (0.055695, 0.0, 0.011038), (0.0, 0.0, 0.0),
             -1.70167993878, 1.70167993878, 1.5, 50.0, 5.70044, (0.01783, 0.00086, 0.19127), (0.06, 0.2722, 0.1361)),
    ArmJoint("s1", "upper_shoulder", "lower_shoulder", (0.069, 0.0, 0.27035), (-HALF_PI, 0.0, 0.0),
             -2.147, 1.047, 1.5, 100.0, 3.22698, (0.06845, 0.00269, -0.00529), (0.06, 0.12, 0.0)),
    ArmJoint("e0", "lower_shoulder", "upper_elbow", (0.102, 0.0, 0.0), (HALF_PI, 0.0, HALF_PI),
             -3.05417993878, 3.05417993878, 1.5, 50.0, 4.31272, (-0.00276, 0.00132, 0.18086), (0.06, 0.273, 0.1365)),
    ArmJoint("e1", "upper_elbow", "lower_elbow", (0.069, 0.0, 0.26242), (-HALF_PI, -HALF_PI, 0.0),
             -0.05, 2.618, 1.5, 50.0, 2.07206, (0.02611, 0.00159, -0.01117), (0.06, 0.10, 0.0)),
    ArmJoint("w0", "lower_elbow", "upper_forearm", (0.10359, 0.0, 0.0), (HALF_PI, 0.0, HALF_PI),
             -3.059, 3.059, 4.0, 15.0, 2.24665, (-0.00168, 0.0046, 0.13952), (0.06, 0.272, 0.136)),
    ArmJoint("w1", "upper_forearm", "lower_forearm", (0.01, 0.0, 0.2707), (-HALF_PI, -HALF_PI, 0.0),
             -HALF_PI, 2.094, 4.0, 15.0, 1.60979, (0.06041, 0.00697, 0.006), (0.06, 0.10, 0.0)),
    ArmJoint("w2", "lower_forearm", "wrist", (0.115975, 0.0, 0.0), (HALF_PI, 0.0, HALF_PI),
             -3.059, 3.059, 4.0, 15.0, 0.35093, (0.00198, 0.00125, 0.01855), (0.06, 0.165, 0.0)),
)
ARM_MOUNT_XYZ = (0.024645, -0.219645, 0.118588)
ARM_MOUNT_YAW = -0.7854
HAND_XYZ = (0.0, 0.0, 0.11355)            # right_wrist -> right_hand (flange)
ENDPOINT_XYZ = (0.0, 0.0, 0.025)          # right_gripper_base -> right_gripper (endpoint, TCP)
HAND_CAMERA_XYZ = (0.03825, 0.012, 0.015355)  # Rethink's own right_hand_camera, rotated -90 deg about z


def _f(v: float) -> str:
    text = f"{v:.11g}"
    return "0" if text == "-0" else text


def _vec(values) -> str:
    return " ".join(_f(v) for v in values)


def _cylinder_inertia(mass: float, radius: float, length: float) -> tuple:
    ixx = mass * (3 * radius**2 + length**2) / 12.0
    return ixx, ixx, mass * radius**2 / 2.0


def _box_inertia(mass: float, size) -> tuple:
    x, y, z = size
    return mass * (y * y + z * z) / 12.0, mass * (x * x + z * z) / 12.0, mass * (x * x + y * y) / 12.0


class _Writer:
    def __init__(self):
        self.lines: list[str] = []

    def link(self, name, mass=1e-4, com=(0, 0, 0), inertia=(1e-8, 1e-8, 1e-8), shapes=(), collide=True):
        """shapes: list of (geometry xml, xyz, rpy, rgba). ``mass=None``: no inertial (a root link, for KDL)."""
        out = [f'  <link name="{name}">']
        if mass is not None:
            out += ["    <inertial>",
                    f'      <origin xyz="{_vec(com)}" rpy="0 0 0"/>',
                    f'      <mass value="{_f(mass)}"/>',
                    f'      <inertia ixx="{_f(inertia[0])}" ixy="0" ixz="0" iyy="{_f(inertia[1])}" iyz="0" '
                    f'izz="{_f(inertia[2])}"/>',
                    "    </inertial>"]
        for geometry, xyz, rpy, rgba in shapes:
            out += ["    <visual>",
                    f'      <origin xyz="{_vec(xyz)}" rpy="{_vec(rpy)}"/>',
                    f"      <geometry>{geometry}</geometry>",
                    f'      <material name="{name}_mat"><color rgba="{_vec(rgba)}"/></material>',
                    "    </visual>"]
            if collide:
                out += ["    <collision>",
                        f'      <origin xyz="{_vec(xyz)}" rpy="{_vec(rpy)}"/>',
                        f"      <geometry>{geometry}</geometry>",
                        "    </collision>"]
        out.append("  </link>")
        self.lines += out

    def joint(self, name, kind, parent, child, xyz=(0, 0, 0), rpy=(0, 0, 0), limits=None, damping=None):
        out = [f'  <joint name="{name}" type="{kind}">',
               f'    <parent link="{parent}"/>',
               f'    <child link="{child}"/>',
               f'    <origin xyz="{_vec(xyz)}" rpy="{_vec(rpy)}"/>']
        if kind == "revolute":
            lower, upper, velocity, effort = limits
            out += ['    <axis xyz="0 0 1"/>',
                    f'    <limit lower="{_f(lower)}" upper="{_f(upper)}" effort="{_f(effort)}" '
                    f'velocity="{_f(velocity)}"/>']
            if damping is not None:
                out.append(f'    <dynamics damping="{_f(damping)}" friction="0"/>')
        out.append("  </joint>")
        self.lines += out


def _cyl(r, length):
    return f'<cylinder radius="{_f(r)}" length="{_f(length)}"/>'


def _box(size):
    return f'<box size="{_vec(size)}"/>'


def _sphere(r):
    return f'<sphere radius="{_f(r)}"/>'


def _arm(w: _Writer, side: str) -> None:
    sign = 1.0 if side == "right" else -1.0  # mirror through the x-z plane for the left arm
    mount = f"{side}_arm_mount"
    w.link(mount)
    w.joint(f"{side}_torso_arm_mount", "fixed", "torso", mount,
            (ARM_MOUNT_XYZ[0], sign * ARM_MOUNT_XYZ[1], ARM_MOUNT_XYZ[2]), (0, 0, sign * ARM_MOUNT_YAW))
    for j in ARM:
        child = f"{side}_{j.child}"
        r, length, zc = j.cylinder
        w.link(child, j.mass, j.com, _cylinder_inertia(j.mass, r, length),
               [(_cyl(r, length), (0, 0, zc), (0, 0, 0), RED if j.suffix in ("s0", "e0", "w0") else DARK)])
        w.joint(f"{side}_{j.suffix}", "revolute", f"{side}_{j.parent}", child, j.xyz, j.rpy,
                (j.lower, j.upper, j.velocity, j.effort), damping=0.7)
        if j.suffix in ("e0", "w0"):
            # Rethink's fixed "visual" helper links cover the upper arm and forearm (they do not twist)
            vis = f"{side}_{j.child}_visual"
            length_vis, x_vis = (0.273, 0.107) if j.suffix == "e0" else (0.272, 0.088)
            w.link(vis, shapes=[(_cyl(0.06, length_vis), (0, 0, length_vis / 2), (0, 0, 0), RED)])
            w.joint(f"{side}_{j.suffix}_fixed", "fixed", f"{side}_{j.parent}", vis, (x_vis, 0, 0), j.rpy)
    hand = f"{side}_hand"
    w.link(hand, 0.19125, (0.01093, 0.00042, -0.01532), _cylinder_inertia(0.19125, 0.04, 0.0464),
           [(_cyl(0.04, 0.0464), (0, 0, -0.0232), (0, 0, 0), GREY)])
    w.joint(hand, "fixed", f"{side}_wrist", hand, HAND_XYZ)
    w.link(f"{side}_gripper_base",
           shapes=[(_box((0.025, 0.075, 0.035)), (0, 0, -0.02), (0, 0, 0), DARK)])
    w.joint(f"{side}_gripper_base", "fixed", hand, f"{side}_gripper_base")
    w.link(f"{side}_gripper")
    w.joint(f"{side}_endpoint", "fixed", f"{side}_gripper_base", f"{side}_gripper", ENDPOINT_XYZ)
    w.link(f"{side}_hand_camera")
    w.joint(f"{side}_hand_camera", "fixed", hand, f"{side}_hand_camera",
            (HAND_CAMERA_XYZ[0], sign * HAND_CAMERA_XYZ[1], HAND_CAMERA_XYZ[2]), (0, 0, -HALF_PI))


def generate() -> str:
    """The URDF text of the project's Baxter (right arm carries the eye-in-hand camera)."""
    w = _Writer()
    w.lines += ['<?xml version="1.0"?>',
                "<!-- Generated by `python -m eyeinhand.sim.description`; do not edit by hand.",
                "     Meshless Baxter: Rethink's published kinematics (baxter_common 1.2.0, baxter.urdf",
                "     variant), primitive shapes of our own, and the paper's eye-in-hand camera. -->",
                '<robot name="baxter">']
    w.link("base", None)  # REP 103 root: x forward, y left, z up; ~0.92 m above the floor on the pedestal
    w.link("torso", 35.3365, (0, 0, 0), _box_inertia(35.3365, (0.42, 0.67, 0.94)),
           [(_box((0.42, 0.67, 0.94)), (-0.01, 0, 0.41), (0, 0, 0), DARK)])
    w.joint("torso_t0", "fixed", "base", "torso")
    w.link("pedestal", 60.86, (0, 0, -0.49), _box_inertia(60.86, (0.92, 0.82, 0.87)),
           [(_box((0.92, 0.82, 0.87)), (-0.04, 0, -0.49), (0, 0, 0), GREY)])
    w.joint("pedestal_fixed", "fixed", "torso", "pedestal")
    w.link("head", 0.547767, (0, 0, 0), (0.0012, 0.0012, 0.0012),
           [(_sphere(0.075), (0, 0, 0.00953), (0, 0, 0), DARK)])
    w.joint("head_pan", "revolute", "torso", "head", (0.06, 0, 0.686), (0, 0, 0), (-1.5708, 1.5708, 1.5, 50.0))
    w.link("screen", 0.440171, (0, 0, 0), (0.002, 0.002, 0.002),
           [(_box((0.01, 0.27, 0.19)), (0, 0, 0), (0, 0, 0), (0.1, 0.3, 0.6, 1.0))], collide=False)
    w.joint("head_nod", "fixed", "head", "screen", (0.1227, 0, 0), (HALF_PI, 0, HALF_PI))
    _arm(w, "right")
    _arm(w, "left")
    # the paper's camera on top of the right tool centre point, looking along the tool axis
    w.link("eih_camera_link", 0.05, (0, 0, 0), _box_inertia(0.05, (0.05, 0.035, 0.03)),
           [(_box((0.05, 0.035, 0.03)), (-0.03, 0, 0), (0, 0, 0), GREY),
            (_cyl(0.008, 0.01), (0.0, 0, 0), (0, HALF_PI, 0), DARK)], collide=False)
    w.joint("eih_camera_mount", "fixed", "right_gripper", "eih_camera_link", CAMERA_OFFSET_M, (0, -HALF_PI, 0))
    w.link("eih_camera_optical")
    w.joint("eih_camera_optical_joint", "fixed", "eih_camera_link", "eih_camera_optical", (0, 0, 0),
            (-HALF_PI, 0, -HALF_PI))
    w.lines.append("</robot>")
    return "\n".join(w.lines) + "\n"


def write(path: str | Path = URDF_PATH) -> None:
    Path(path).write_text(generate())


if __name__ == "__main__":
    sys.stdout.write(generate())
