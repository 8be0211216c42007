"""Geometry of the artificial sweet-pepper plant (numpy only): leaf blades, lobed peppers, wires.

Every function returns plain arrays in the ``base`` frame, so the geometry can be checked without a
renderer; :mod:`eyeinhand.sim.world` turns them into pybullet bodies.

* :func:`leaf_blade` - a thin curved surface (ovate outline, droop along the midrib, curl across),
  double-sided so it renders from both faces.
* :func:`pepper` - a lobed bell pepper (blocky profile, ``lobes`` ridges, dimpled shoulders).
* :func:`leaf_layout` - where each leaf's wire petiole starts on the stem and where its blade begins.
* :func:`backdrop_box` - where the textured wall behind the plant stands.
"""
from __future__ import annotations

import math

import numpy as np

from eyeinhand.sim.scene import Fruit, Leaf, Occluder, Plant


class Mesh:
    """Triangle mesh: vertices (N, 3), triangle indices (M, 3), vertex normals (N, 3), uvs (N, 2)."""

    def __init__(self, vertices, indices, normals, uvs):
        self.vertices = np.asarray(vertices, float)
        self.indices = np.asarray(indices, int)
        self.normals = np.asarray(normals, float)
        self.uvs = np.asarray(uvs, float)


def _grid_mesh(points: np.ndarray, double_sided: bool = False, wrap_u: bool = False) -> Mesh:
    """Mesh of a (nu, nv, 3) grid of points; faces are counter-clockwise seen along +normal."""
    nu, nv, _ = points.shape
    idx = np.arange(nu * nv).reshape(nu, nv)
    tris = []
    rows = nu if wrap_u else nu - 1
    for i in range(rows):
        i2 = (i + 1) % nu
        for j in range(nv - 1):
            a, b, c, d = idx[i, j], idx[i2, j], idx[i2, j + 1], idx[i, j + 1]
            tris += [(a, b, c), (a, c, d)]
    tris = np.array(tris)
    verts = points.reshape(-1, 3)
    normals = np.zeros_like(verts)
    face_n = np.cross(verts[tris[:, 1]] - verts[tris[:, 0]], verts[tris[:, 2]] - verts[tris[:, 0]])
    for k in range(3):
        np.add.at(normals, tris[:, k], face_n)
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    u, v = np.meshgrid(np.linspace(0, 1, nu), np.linspace(0, 1, nv), indexing="ij")
    uvs = np.stack([u.ravel(), v.ravel()], axis=1)
    if double_sided:
        n = len(verts)
        verts = np.vstack([verts, verts])
        normals = np.vstack([normals, -normals])
        uvs = np.vstack([uvs, uvs])
        tris = np.vstack([tris, tris[:, ::-1] + n])
    return Mesh(verts, tris, normals, uvs)


def _frame(direction: np.ndarray, up_hint=(0.0, 0.0, 1.0)) -> np.ndarray:
    """Rotation whose x axis is ``direction`` and whose z axis is as close to ``up_hint`` as possible."""
    x = direction / np.linalg.norm(direction)
    up = np.asarray(up_hint, float)
    if abs(np.dot(up, x)) > 0.99:
        up = np.array([1.0, 0.0, 0.0]) if abs(x[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    y = np.cross(up, x)
    y /= np.linalg.norm(y)
    return np.stack([x, y, np.cross(x, y)], axis=1)


def _rot_x(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def blade_points(length: float, width: float, droop: float, curl: float, nu: int = 12, nv: int = 7) -> np.ndarray:
    """Blade grid in its own frame: x along the midrib from the base, y across, z the upper face."""
    u = np.linspace(0.0, 1.0, nu)
    v = np.linspace(-1.0, 1.0, nv)
    uu, vv = np.meshgrid(u, v, indexing="ij")
    half_width = 0.5 * width * np.sin(np.pi * np.clip(uu, 0, 1) ** 0.75) ** 0.9 + 0.002
    x = uu * length
    y = vv * half_width
    z = -0.5 * droop * x**2 + 0.5 * curl * y**2
    return np.stack([x, y, z], axis=-1)


def leaf_layout(plant: Plant, leaf: Leaf) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(petiole start on the stem, blade base, blade rotation) of a stem-attached leaf, in base."""
    foot = np.asarray(plant.position)
    az = math.radians(leaf.azimuth_deg)
    rise = math.radians(leaf.petiole_rise_deg)
    out = np.array([math.cos(az), math.sin(az), 0.0])
    start = foot + np.array([0.0, 0.0, leaf.height_m]) + out * plant.stem_radius_m
    base = start + leaf.petiole_length_m * np.array([math.cos(rise) * out[0], math.cos(rise) * out[1], math.sin(rise)])
    yaw = az + math.radians(leaf.yaw_deg)
    pitch = math.radians(leaf.pitch_deg)
    direction = np.array([math.cos(pitch) * math.cos(yaw), math.cos(pitch) * math.sin(yaw), math.sin(pitch)])
    rot = _frame(direction) @ _rot_x(math.radians(leaf.roll_deg))
    return start, base, rot


def leaf_blade(plant: Plant, leaf: Leaf) -> tuple[Mesh, np.ndarray, np.ndarray]:
    """(blade mesh in base, petiole start, petiole end) of a stem-attached leaf."""
    start, base, rot = leaf_layout(plant, leaf)
    pts = blade_points(leaf.length_m, leaf.width_m, leaf.droop_per_m, leaf.curl_per_m)
    world = pts @ rot.T + base
    return _grid_mesh(world, double_sided=True), start, base


def occluder_blade(plant: Plant, fruit: Fruit, occ: Occluder) -> tuple[Mesh, np.ndarray, np.ndarray]:
    """A blade centred ``occ.distance_m`` from the fruit centre along (bearing, elevation), facing the fruit,
    with a petiole from the stem at the blade base's height."""
    b, e = math.radians(occ.bearing_deg), math.radians(occ.elevation_deg)
    d = np.array([math.cos(e) * math.cos(b), math.cos(e) * math.sin(b), math.sin(e)])
    centre = np.asarray(fruit.position) + occ.distance_m * d
    foot = np.asarray(plant.position)
    # midrib: horizontal, perpendicular to d, pointing away from the stem
    side = np.cross([0.0, 0.0, 1.0], d)
    if np.linalg.norm(side) < 1e-6:
        side = np.array([1.0, 0.0, 0.0])
    side /= np.linalg.norm(side)
    to_centre = centre[:2] - foot[:2]
    if np.dot(side[:2], to_centre) < 0:
        side = -side
    normal = -d  # the blade's upper face (and its curled edges) turn towards the fruit
    rot = np.stack([side, np.cross(normal, side), normal], axis=1)
    pts = blade_points(occ.length_m, occ.width_m, 0.0, occ.curl_per_m)
    pts[..., 0] -= 0.5 * occ.length_m
    world = pts @ rot.T + centre
    base = centre - 0.5 * occ.length_m * side
    horizontal = base[:2] - foot[:2]
    dist = np.linalg.norm(horizontal)
    unit = horizontal / dist if dist > 1e-9 else np.array([1.0, 0.0])
    start = np.array([*(foot[:2] + unit * plant.stem_radius_m), base[2]])
    return _grid_mesh(world, double_sided=True), start, base


def pepper(fruit: Fruit, nu: int = 28, nv: int = 18) -> Mesh:
    """Lobed bell-pepper surface around the origin (translate by fruit.position), z up."""
    r = 0.5 * fruit.diameter_m
    h = 0.5 * fruit.height_m
    theta = np.linspace(0.0, 2 * np.pi, nu, endpoint=False)
    phi = np.linspace(0.0, np.pi, nv)
    tt, pp = np.meshgrid(theta, phi, indexing="ij")
    lobes = 1.0 + fruit.lobe_depth * np.cos(fruit.lobes * tt) if fruit.lobes else np.ones_like(tt)
    rho = np.sin(pp) ** 0.55 * (1.0 - 0.12 * pp / np.pi)          # blocky, slightly tapering to the bottom
    z = h * np.cos(pp)
    z -= 0.35 * h * np.exp(-((pp / 0.45) ** 2))                   # dimple around the peduncle
    z += 0.12 * h * np.exp(-(((np.pi - pp) / 0.5) ** 2)) * (lobes - 1.0) / max(fruit.lobe_depth, 1e-6) \
        if fruit.lobes else 0.0                                   # bumps of the lobes at the blossom end
    x = r * rho * lobes * np.cos(tt)
    y = r * rho * lobes * np.sin(tt)
    pts = np.stack([x, y, z], axis=-1)
    mesh = _grid_mesh(pts, wrap_u=True)
    # outward normals: the grid runs theta (u) then phi (v, downwards), so flip if they point inwards
    if np.mean(np.sum(mesh.normals * mesh.vertices, axis=1)) < 0:
        mesh = Mesh(mesh.vertices, mesh.indices[:, ::-1], -mesh.normals, mesh.uvs)
    return mesh


def pepper_top(fruit: Fruit) -> np.ndarray:
    """Top of the fruit (where the peduncle starts), in base."""
    return np.asarray(fruit.position) + np.array([0.0, 0.0, 0.5 * fruit.height_m * 0.75])


def stem_point_towards(plant: Plant, point: np.ndarray, rise_m: float = 0.04) -> np.ndarray:
    """The point on the stem surface nearest to ``point``, ``rise_m`` higher (peduncles grow upwards)."""
    foot = np.asarray(plant.position)
    horizontal = point[:2] - foot[:2]
    dist = np.linalg.norm(horizontal)
    unit = horizontal / dist if dist > 1e-9 else np.array([1.0, 0.0])
    z = np.clip(point[2] + rise_m, foot[2], foot[2] + plant.stem_height_m)
    return np.array([*(foot[:2] + unit * plant.stem_radius_m), z])


BACKDROP_HALF_EXTENTS_M = (0.01, 1.6, 1.2)   # the backdrop box: thickness, width, height halves, m


def backdrop_box(plant: Plant, floor_z_m: float) -> tuple[np.ndarray, float]:
    """Centre (base, m) and yaw (rad) of the backdrop box: 0.9 m behind the stem foot as seen from the
    robot's base, standing on the floor; its half extents are BACKDROP_HALF_EXTENTS_M."""
    foot = np.asarray(plant.position, float)
    away = foot[:2] / max(np.linalg.norm(foot[:2]), 1e-6)
    return np.array([*(foot[:2] + away * 0.9), floor_z_m + BACKDROP_HALF_EXTENTS_M[2]]), math.atan2(away[1], away[0])
