"""The pybullet world: the Baxter body and the sweet-pepper plant of a scene (no dynamics, no camera).

:class:`World` loads the URDF (the arm's link angles are set from outside with :meth:`World.set_arm`;
pybullet integrates nothing), builds the floor, the backdrop, the pole, the leaves, the fruits and
their peduncles from :mod:`eyeinhand.sim.plant` geometry with seeded textures, moves fruits and answers
contact queries. :func:`mesh_body` turns a plant mesh into a pybullet body in any client.
"""
from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np

from eyeinhand.geometry import matrix_to_quat
from eyeinhand.sim import plant
from eyeinhand.sim.description import LEFT_ARM_JOINTS, RIGHT_ARM_JOINTS
from eyeinhand.sim.scene import Scene

PEDUNCLE_GREEN = (0.20, 0.38, 0.10)
PETIOLE_GREEN = (0.30, 0.36, 0.22)
DETACHED_DROP_M = 100.0  # a harvested fruit's bodies go this far down, out of every view, m


_MESH_NUMBERS = itertools.count(1)
_TEXTURE_NUMBERS = itertools.count(1)


def _obj_file(mesh: plant.Mesh, folder: Path) -> str:
    """Write ``mesh`` as a Wavefront OBJ in ``folder`` (EGL's shape converter loads files, not vertices)."""
    path = folder / f"mesh{next(_MESH_NUMBERS)}.obj"
    lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in mesh.vertices]
    lines += [f"vt {u:.5f} {v:.5f}" for u, v in mesh.uvs]
    lines += [f"vn {x:.5f} {y:.5f} {z:.5f}" for x, y, z in mesh.normals]
    lines += [f"f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}" for a, b, c in mesh.indices + 1]
    path.write_text("\n".join(lines) + "\n")
    return str(path)


def mesh_body(pb, client, mesh: plant.Mesh, rgba, folder: Path, position=(0, 0, 0), texture: int | None = None,
              collision_radius: float | None = None) -> int:
    """A static body of ``mesh`` (colour ``rgba``, optional texture, optional collision sphere) in ``client``."""
    vis = client.createVisualShape(pb.GEOM_MESH, fileName=_obj_file(mesh, folder), rgbaColor=list(rgba),
                                   specularColor=[0.2, 0.2, 0.2])
    col = client.createCollisionShape(pb.GEOM_SPHERE, radius=collision_radius) if collision_radius is not None else -1
    body = client.createMultiBody(0, col, vis, list(position))
    client.changeVisualShape(body, -1, rgbaColor=list(rgba))  # OBJ without a material: set the colour here
    if texture is not None:
        client.changeVisualShape(body, -1, textureUniqueId=texture)
    return body


class World:
    """Baxter and the plant of ``scene`` in the pybullet ``client``; files it writes go to ``folder``."""

    def __init__(self, pb, client, scene: Scene, urdf: str | Path, left_positions, folder: Path):
        self._pb, self._p, self.scene, self.folder = pb, client, scene, Path(folder)
        client.setGravity(0, 0, 0)
        self.robot = client.loadURDF(str(urdf), useFixedBase=True, flags=pb.URDF_USE_MATERIAL_COLORS_FROM_MTL)
        self.joint_index: dict[str, int] = {}
        for i in range(client.getNumJoints(self.robot)):
            self.joint_index[client.getJointInfo(self.robot, i)[1].decode()] = i
        for name, value in zip(LEFT_ARM_JOINTS, left_positions):
            client.resetJointState(self.robot, self.joint_index[name], value)
        self._arm_q = None
        self.fruit_offsets = [np.zeros(3) for _ in scene.fruits]
        self.detached: set[int] = set()
        self._build_plant()
        for index in scene.harvested:  # picked on an earlier visit: not on the plant any more
            self.detach_fruit(index)

    # --- the robot ------------------------------------------------------------------------------------
    def set_arm(self, q, q_dot) -> None:
        """Put the right arm's links at angles ``q`` (7,) rad with velocities ``q_dot`` (7,) rad/s."""
        if self._arm_q is not None and np.array_equal(self._arm_q, q):
            return
        self._arm_q = np.array(q, float)
        for name, angle, rate in zip(RIGHT_ARM_JOINTS, q, q_dot):
            self._p.resetJointState(self.robot, self.joint_index[name], float(angle), float(rate))

    def arm_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(angles rad, velocities rad/s) of the right arm's links as pybullet holds them."""
        states = self._p.getJointStates(self.robot, [self.joint_index[n] for n in RIGHT_ARM_JOINTS])
        return np.array([s[0] for s in states]), np.array([s[1] for s in states])

    def stem_contact(self) -> bool:
        """True when any robot link touches the pole or a fruit peduncle (hard obstacles)."""
        self._p.performCollisionDetection()
        return any(self._p.getClosestPoints(self.robot, body, 0.0) for body in self.obstacles if body >= 0)

    # --- fruits ---------------------------------------------------------------------------------------
    def fruit_position(self, index: int) -> np.ndarray:
        """Centre of fruit ``index`` in base, m (where the scene put it plus every push since)."""
        return np.asarray(self.scene.fruits[index].position) + self.fruit_offsets[index]

    def move_fruit(self, index: int, delta) -> None:
        """Move fruit ``index`` and its peduncle by ``delta`` (3,) m in base."""
        delta = np.asarray(delta, float)
        self.fruit_offsets[index] = self.fruit_offsets[index] + delta
        for body in (self.fruit_bodies[index], self.peduncle_bodies[index]):
            if body < 0:
                continue
            pos, orn = self._p.getBasePositionAndOrientation(body)
            self._p.resetBasePositionAndOrientation(body, list(np.asarray(pos) + delta), orn)

    def detach_fruit(self, index: int) -> None:
        """Take fruit ``index`` and its peduncle off the plant (harvested): out of every view and every contact.

        The bodies move far below the floor (the renderers keep their body lists); ``fruit_position`` keeps
        where the fruit hung."""
        if index in self.detached:
            return
        self.detached.add(index)
        for body in (self.fruit_bodies[index], self.peduncle_bodies[index]):
            if body < 0:
                continue
            pos, orn = self._p.getBasePositionAndOrientation(body)
            self._p.resetBasePositionAndOrientation(body, [pos[0], pos[1], pos[2] - DETACHED_DROP_M], orn)
        if self.peduncle_bodies[index] in self.obstacles:
            self.obstacles.remove(self.peduncle_bodies[index])

    # --- building -------------------------------------------------------------------------------------
    def _texture(self, name: str, base_rgb, contrast: float, blob_px: int, seed: int, detail: float = 0.3,
                 detail_px: int = 1, veins: float = 0.0) -> int:
        """A seeded noise texture (so SLAM finds gradients on large surfaces); returns a pybullet texture id.

        Brightness = base * (1 + contrast * (blobs + detail * fine noise)): blobs of ``blob_px`` texels
        and a finer octave of ``detail_px`` texels (1 = per-texel noise). ``veins`` > 0 adds a leaf's
        lighter midrib along the texture's v axis with side veins, relative brightness ``veins``.
        Brightness only (all channels scaled alike), so hue (CIELab a) is kept."""
        import cv2

        rng = np.random.default_rng(seed)
        small = rng.uniform(-1, 1, (256 // blob_px + 1, 256 // blob_px + 1, 1))
        field = cv2.resize(small, (256, 256), interpolation=cv2.INTER_CUBIC)[..., None]
        if detail_px <= 1:
            fine = rng.uniform(-1, 1, (256, 256, 1)) * detail
        else:
            coarse = rng.uniform(-1, 1, (256 // detail_px + 1, 256 // detail_px + 1))
            fine = cv2.resize(coarse, (256, 256), interpolation=cv2.INTER_LINEAR)[..., None] * detail
        img = np.asarray(base_rgb)[None, None, :] * (1 + contrast * (field + fine))
        if veins > 0:
            u = np.linspace(-1, 1, 256)[None, :]
            v = np.linspace(0, 1, 256)[:, None]
            midrib = np.exp(-(u / 0.03) ** 2)
            side = np.exp(-(((v - 0.35 * np.abs(u)) * 10.0) % 1.0 - 0.5) ** 2 / 0.004) * (np.abs(u) > 0.03)
            img = img * (1 + veins * np.maximum(midrib, 0.6 * side))[..., None]
        img = np.clip(img, 0, 1)
        path = self.folder / f"{name}{next(_TEXTURE_NUMBERS)}.png"  # pybullet keeps a texture per file name
        cv2.imwrite(str(path), (img[..., ::-1] * 255).astype(np.uint8))
        return self._p.loadTexture(str(path))

    def _segment(self, a, b, radius, rgba, collide: bool) -> int:
        """A cylinder body from point a to point b."""
        p = self._p
        a, b = np.asarray(a, float), np.asarray(b, float)
        axis = b - a
        length = float(np.linalg.norm(axis))
        if length < 1e-6:
            return -1
        z = axis / length
        rot = plant._frame(z)  # x = z-direction; permute so the cylinder's z is along the segment
        rot = np.stack([rot[:, 1], rot[:, 2], rot[:, 0]], axis=1)
        vis = p.createVisualShape(self._pb.GEOM_CYLINDER, radius=radius, length=length, rgbaColor=list(rgba))
        col = p.createCollisionShape(self._pb.GEOM_CYLINDER, radius=radius, height=length) if collide else -1
        return p.createMultiBody(0, col, vis, list((a + b) / 2), list(matrix_to_quat(rot)))

    def _mesh_body(self, mesh: plant.Mesh, rgba, position=(0, 0, 0), texture: int | None = None,
                   collision_radius: float | None = None) -> int:
        return mesh_body(self._pb, self._p, mesh, rgba, self.folder, position, texture, collision_radius)

    def _build_plant(self) -> None:
        p, pb, s = self._p, self._pb, self.scene
        scene_plant = s.plant
        seed = s.seed
        # floor and (optionally) a backdrop behind the plant, with seeded textures
        floor_vis = p.createVisualShape(pb.GEOM_BOX, halfExtents=[3, 3, 0.01], rgbaColor=[0.45, 0.43, 0.40, 1])
        floor = p.createMultiBody(0, -1, floor_vis, [0, 0, s.floor_z_m - 0.01])
        p.changeVisualShape(floor, -1, textureUniqueId=self._texture("floor", (0.45, 0.43, 0.40), 0.35, 16, seed))
        self.obstacles = []
        foot = np.asarray(scene_plant.position)
        if s.backdrop:
            centre, yaw = plant.backdrop_box(scene_plant, s.floor_z_m)
            vis = p.createVisualShape(pb.GEOM_BOX, halfExtents=list(plant.BACKDROP_HALF_EXTENTS_M),
                                      rgbaColor=[0.75, 0.76, 0.78, 1])
            back = p.createMultiBody(0, -1, vis, centre.tolist(), p.getQuaternionFromEuler([0, 0, yaw]))
            # a greenhouse wall is not blank: broad blotches plus 2-texel (2.5 cm) structure, which the
            # hand camera resolves at the backdrop's 1.1-1.9 m, so semi-dense SLAM finds depth on it
            p.changeVisualShape(back, -1, textureUniqueId=self._texture("backdrop", (0.72, 0.74, 0.78), 0.25, 8,
                                                                        seed + 1, detail=1.2, detail_px=2))
        # the pole: a thin wooden stem from the floor up (hard obstacle)
        top = foot + np.array([0, 0, scene_plant.stem_height_m])
        bottom = np.array([foot[0], foot[1], min(foot[2], s.floor_z_m)])
        self.stem = self._segment(bottom, top, scene_plant.stem_radius_m, (*scene_plant.stem_colour, 1), collide=True)
        self.obstacles.append(self.stem)
        # leaves: mottling the camera resolves (16-texel blobs, 6-texel detail on a ~0.2 m blade) and veins
        leaf_tex = self._texture("leaf", (1.0, 1.0, 1.0), 0.2, 16, seed + 2, detail=0.6, detail_px=6, veins=0.35)
        self.leaf_bodies = []
        for leaf in s.leaves:
            mesh, start, base = plant.leaf_blade(scene_plant, leaf)
            self.leaf_bodies.append(self._mesh_body(mesh, (*leaf.colour, 1), texture=leaf_tex))
            self._segment(start, base, 0.0015, (*PETIOLE_GREEN, 1), collide=False)
        for occ in s.occluders:
            mesh, start, base = plant.occluder_blade(scene_plant, s.fruits[occ.fruit], occ)
            self.leaf_bodies.append(self._mesh_body(mesh, (*occ.colour, 1), texture=leaf_tex))
            self._segment(start, base, 0.0015, (*PETIOLE_GREEN, 1), collide=False)
        self.fruit_bodies, self.peduncle_bodies, self.fruit_meshes = [], [], []
        for fruit in s.fruits:
            mesh = plant.pepper(fruit)
            self.fruit_meshes.append(mesh)
            self.fruit_bodies.append(self._mesh_body(mesh, (*fruit.colour, 1), fruit.position,
                                                     collision_radius=0.5 * fruit.diameter_m))
            ped = -1
            if fruit.peduncle:
                start = plant.pepper_top(fruit)
                ped = self._segment(start, plant.stem_point_towards(scene_plant, start), 0.006, (*PEDUNCLE_GREEN, 1),
                                    collide=True)
                self.obstacles.append(ped)
            self.peduncle_bodies.append(ped)
