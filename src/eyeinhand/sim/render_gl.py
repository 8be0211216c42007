"""The hand camera's renderer of our own: OpenGL 3.3 through moderngl on a headless EGL context (no ROS).

It draws what a pybullet world holds, read back from pybullet itself: the visual shapes of every body
(``getVisualShapeData``: boxes, cylinders, spheres, OBJ meshes, their colours and local frames), their
poses at render time (``getBasePositionAndOrientation``, ``getLinkStates``), and the colours and
textures the world was given after creation, which pybullet does not report back; :class:`SceneClient`
(the simulator's pybullet client) keeps a note of those.

One pass writes three attachments: the shaded colour, the body id per pixel (pybullet's segmentation
encoding without link bits: the body unique id, -1 where nothing was hit) and 1/z (z along the optical
axis, so 0 = nothing hit = depth inf). The shading is that of pybullet's OpenGL renderer (its EGL
plugin): half-Lambert diffuse over a fixed ambient of 0.5, a Phong highlight (shininess 41, strength
0.5) from a point at the light direction vector, surfaces facing away from the light at 0.7 of their
brightness, pybullet's geometry for primitives (convex hulls with normals pointing away from the shape's
centre, spherical texture coordinates) and back faces culled. It leaves out pybullet's shadow map (a
4096 x 4096 depth pass every frame). The view and projection are the caller's (the simulator's
camera_info model), so pixels land where camera_info says.

    renderer = GLRenderer(client)    # client: the SceneClient the world was built through, after the build
    rgb, depth, seg = renderer.render(view, proj, width, height, light_direction)   # getCameraImage's matrices
"""
from __future__ import annotations

import contextlib
import ctypes
import functools
import math
from pathlib import Path

import numpy as np
import pybullet
from pybullet_utils import bullet_client

from eyeinhand.errors import ConfigError

GEOM_SPHERE, GEOM_BOX, GEOM_CYLINDER, GEOM_MESH, GEOM_CAPSULE = 2, 3, 4, 5, 7
CYLINDER_STEPS = 32        # pybullet's tessellation of cylinders and capsules
HULL_MARGIN_M = 0.001      # the collision margin pybullet gives the convex shapes it renders
AMBIENT = 0.5              # pybullet's OpenGL shaders: fixed ambient, specular colour and shininess
SPECULAR = 0.5
SHININESS = 41             # an integer: the shader raises to it by repeated squaring
BACKGROUND = (0.7, 0.7, 0.8)  # pybullet's clear colour, where nothing is hit
# shapes with texels (largest extent / texture width) at least this large, m (the floor's and the backdrop's,
# 1-2 cm), and untextured ones are drawn with bilinear filtering: the hand camera (fx 517 px) sees 1 cm as
# more than a pixel out to 5 m, so their textures are magnified, where trilinear filtering (pybullet's) is
# bilinear, and llvmpipe skips its level-of-detail computation (~1 ms per 640x480 frame). Smaller texels
# (leaves, fruit) keep mipmaps.
MAGNIFIED_TEXEL_M = 0.01
AWAY_FROM_LIGHT = 0.7      # 1 - pybullet's shadow intensity 0.3, applied to surfaces facing away from the light


class SceneClient(bullet_client.BulletClient):
    """A pybullet client that notes the textures it loads and the colours and textures it assigns.

    pybullet's getVisualShapeData reports neither a colour set by changeVisualShape on an OBJ mesh nor
    where a texture came from; :class:`GLRenderer` needs both."""

    def __init__(self, connection_mode):
        super().__init__(connection_mode=connection_mode)
        self.texture_files: dict[int, str] = {}
        self.shape_colours: dict[tuple[int, int], tuple] = {}
        self.shape_textures: dict[tuple[int, int], int] = {}

    def loadTexture(self, fileName):  # noqa: N802, N803 - pybullet's names
        tex = self.__getattr__("loadTexture")(fileName)
        self.texture_files[tex] = str(fileName)
        return tex

    def changeVisualShape(self, objectUniqueId, linkIndex, **kwargs):  # noqa: N802, N803 - pybullet's names
        self.__getattr__("changeVisualShape")(objectUniqueId, linkIndex, **kwargs)
        if "rgbaColor" in kwargs:
            self.shape_colours[(objectUniqueId, linkIndex)] = tuple(float(c) for c in kwargs["rgbaColor"])
        if kwargs.get("textureUniqueId", -1) >= 0:
            self.shape_textures[(objectUniqueId, linkIndex)] = int(kwargs["textureUniqueId"])


# --- geometry as pybullet's renderer builds it ------------------------------------------------------
def _outward(vertices: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """Triangles of a centred convex shape, each wound counter-clockwise seen from outside."""
    a, b, c = (vertices[tris[:, k]] for k in range(3))
    flip = np.einsum("ij,ij->i", np.cross(b - a, c - a), a + b + c) < 0
    tris = tris.copy()
    tris[flip] = tris[flip][:, ::-1]
    return tris


def _hull_attributes(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """pybullet's normals (away from the centre) and spherical texture coordinates of hull vertices."""
    normals = vertices / np.maximum(np.linalg.norm(vertices, axis=1, keepdims=True), 1e-12)
    uvs = np.stack([np.arctan2(normals[:, 0], normals[:, 2]) / (2 * math.pi) + 0.5, normals[:, 1] * 0.5 + 0.5], 1)
    return normals, uvs


def box_mesh(size) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(vertices, normals, uvs, triangles) of a box of full ``size`` (3,) centred at the origin."""
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float) * 0.5 * np.asarray(size)
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    tris = np.array([t for a, b, c, d in faces for t in ((a, b, c), (a, c, d))])
    normals, uvs = _hull_attributes(corners)
    return corners, normals, uvs, _outward(corners, tris)


def _unit_sphere_points() -> np.ndarray:
    """Bullet's 42 sample directions for hulls of implicit shapes: a once-subdivided icosahedron, poles on z."""
    ring = math.atan(0.5)  # elevation of the icosahedron's two rings of five vertices
    verts = [(0.0, 0.0, -1.0), (0.0, 0.0, 1.0)]
    for k in range(5):
        low, high = math.radians(-36 - 72 * k), math.radians(-72 - 72 * k)
        verts.append((math.cos(ring) * math.cos(low), math.cos(ring) * math.sin(low), -math.sin(ring)))
        verts.append((math.cos(ring) * math.cos(high), math.cos(ring) * math.sin(high), math.sin(ring)))
    verts = np.array(verts)
    d = np.linalg.norm(verts[:, None] - verts[None], axis=2)
    edges = np.argwhere(np.triu(np.abs(d - d[d > 1e-9].min()) < 1e-6))
    mids = verts[edges[:, 0]] + verts[edges[:, 1]]
    return np.vstack([verts, mids / np.linalg.norm(mids, axis=1, keepdims=True)])


def _support_hull(points: np.ndarray, margin: float):
    """(vertices, normals, uvs, triangles) of pybullet's render mesh of a convex shape given by ``points``:
    Bullet's btShapeHull keeps the support point (plus ``margin`` along the direction) of each of 42
    directions, so a 32-sided cylinder renders with fewer sides, as in pybullet."""
    from scipy.spatial import ConvexHull

    dirs = _unit_sphere_points()
    support = points[np.argmax(dirs @ points.T, axis=1)] + margin * dirs
    hull = ConvexHull(support)
    used, tris = np.unique(hull.simplices, return_inverse=True)
    verts = support[used]
    normals, uvs = _hull_attributes(verts)
    return verts, normals, uvs, _outward(verts, tris.reshape(-1, 3))


def cylinder_mesh(length: float, radius: float, capsule: bool = False):
    """A cylinder (or capsule) along z as pybullet builds it: the hull of 32 points on each rim (and the poles)."""
    ang = 2 * math.pi * np.arange(CYLINDER_STEPS) / CYLINDER_STEPS
    ring = np.stack([radius * np.sin(ang), radius * np.cos(ang)], 1)
    points = np.vstack([np.hstack([ring, np.full((CYLINDER_STEPS, 1), z)]) for z in (0.5 * length, -0.5 * length)])
    if capsule:
        points = np.vstack([points, [[0, 0, 0.5 * length + radius], [0, 0, -0.5 * length - radius]]])
    return _support_hull(points, HULL_MARGIN_M)


def sphere_mesh(radius: float):
    """A sphere as pybullet's hull of it: ``radius`` times Bullet's 42 sample directions."""
    return _support_hull(radius * _unit_sphere_points(), 0.0)


def obj_mesh(path: str, scale) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(vertices, normals, uvs, triangles) of a triangulated Wavefront OBJ, one vertex per distinct v/vt/vn."""
    v, vt, vn, corners = [], [], [], []
    for line in Path(path).read_text().splitlines():
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "v":
            v.append([float(x) for x in parts[1:4]])
        elif parts[0] == "vt":
            vt.append([float(x) for x in parts[1:3]])
        elif parts[0] == "vn":
            vn.append([float(x) for x in parts[1:4]])
        elif parts[0] == "f":
            refs = [(p.split("/") + ["", ""])[:3] for p in parts[1:]]
            face = [tuple(int(r) - 1 if r else -1 for r in ref) for ref in refs]
            corners += [c for k in range(1, len(face) - 1) for c in (face[0], face[k], face[k + 1])]
    if not corners:
        raise ConfigError(f"render_gl: mesh {path} has no faces")
    keys, inverse = np.unique(np.array(corners), axis=0, return_inverse=True)
    v, vt, vn = np.array(v, float) * np.asarray(scale, float), np.array(vt or [[0.5, 0.5]]), np.array(vn or [[0, 0, 1]])
    verts = v[keys[:, 0]]
    uvs = np.where(keys[:, 1:2] >= 0, vt[np.maximum(keys[:, 1], 0)], 0.5)
    normals = np.where(keys[:, 2:3] >= 0, vn[np.maximum(keys[:, 2], 0)], [0.0, 1.0, 0.0])
    return verts, normals, uvs, inverse.reshape(-1, 3)


def _quat_matrices(q: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotation matrices of (N, 4) quaternions x, y, z, w."""
    x, y, z, w = q.T
    return np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
                     2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
                     2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], 1).reshape(-1, 3, 3)


def _pose(position, quaternion) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = _quat_matrices(np.asarray([quaternion], float))[0]
    t[:3, 3] = position
    return t


def _power_statements(exponent: int) -> str:
    """GLSL statements returning x^exponent by repeated squaring: llvmpipe's pow (exp2 of log2) costs more."""
    statements, bits = ["float p = 1.0;"], bin(exponent)[:1:-1]
    for k, bit in enumerate(bits):
        statements += (["p *= x;"] if bit == "1" else []) + (["x *= x;"] if k < len(bits) - 1 else [])
    return " ".join(statements + ["return p;"])


VERTEX_SHADER = """
#version 330
uniform sampler2D frames;   // row k: the 4x4 world pose of frame k, one column per texel
uniform mat4 view_proj;
in vec3 in_position;
in vec3 in_normal;
in vec2 in_uv;
in vec4 in_colour;
in int in_frame;
in int in_body;
in int in_layer;
out vec3 world_position;
out vec3 world_normal;
out vec2 uv;
flat out vec4 colour;
flat out int layer;
flat out int body;
void main() {
    mat4 model = mat4(texelFetch(frames, ivec2(0, in_frame), 0), texelFetch(frames, ivec2(1, in_frame), 0),
                      texelFetch(frames, ivec2(2, in_frame), 0), texelFetch(frames, ivec2(3, in_frame), 0));
    vec4 p = model * vec4(in_position, 1.0);
    world_position = p.xyz;
    world_normal = mat3(model) * in_normal;
    uv = in_uv;
    colour = in_colour;
    layer = in_layer;
    body = in_body;
    gl_Position = view_proj * p;
}
"""

FRAGMENT_SHADER = f"""
#version 330
uniform sampler2DArray textures;
uniform vec3 light;  // the light direction, a unit vector; pybullet also puts its point light there
uniform vec3 camera_position;
in vec3 world_position;
in vec3 world_normal;
in vec2 uv;
flat in vec4 colour;
flat in int layer;
flat in int body;
layout(location = 0) out vec4 out_colour;
layout(location = 1) out int out_body;
layout(location = 2) out float out_inverse_z;
float shininess_power(float x) {{
    {_power_statements(SHININESS)}
}}
void main() {{
    vec3 texel = colour.rgb * texture(textures, vec3(uv, float(layer))).rgb;
    vec3 n = normalize(world_normal);
    float facing = dot(n, light);
    float intensity = 0.5 + 0.5 * clamp(facing, -1.0, 1.0);
    float specular = 0.0;
    if (facing >= 0.0) {{
        vec3 to_light = normalize(light - world_position);
        vec3 to_camera = normalize(camera_position - world_position);
        specular = shininess_power(max(0.0, dot(to_camera, reflect(-to_light, n)))) * {SPECULAR:.3f};
    }} else {{
        intensity *= {AWAY_FROM_LIGHT:.3f};
    }}
    float shade = intensity * (1.0 - {AMBIENT:.3f}) + {AMBIENT:.3f} + specular;
    out_colour = vec4(texel * shade, 1.0);
    out_body = body + 1;
    out_inverse_z = gl_FragCoord.w;  // 1 / clip w = 1 / z along the optical axis
}}
"""


@functools.lru_cache(maxsize=1)
def _egl():
    lib = ctypes.CDLL("libEGL.so.1")
    for name in ("eglGetCurrentDisplay", "eglGetCurrentSurface", "eglGetCurrentContext"):
        getattr(lib, name).restype = ctypes.c_void_p
    lib.eglGetCurrentSurface.argtypes = [ctypes.c_int]
    lib.eglMakeCurrent.argtypes = [ctypes.c_void_p] * 4
    return lib


def _current_egl() -> tuple | None:
    """The EGL context current on this thread (pybullet's EGL plugin keeps its own current), or None."""
    try:
        lib = _egl()
    except OSError:
        return None
    context = lib.eglGetCurrentContext()
    if not context:
        return None
    return lib.eglGetCurrentDisplay(), lib.eglGetCurrentSurface(0x3059), lib.eglGetCurrentSurface(0x305A), context


def _restore_egl(previous: tuple | None) -> None:
    """Make ``previous`` current again: creating a context makes it current, and pybullet's EGL plugin
    draws into whatever context is current (it crashes in ours)."""
    if previous is not None:
        _egl().eglMakeCurrent(*previous)


class GLRenderer:
    """Renders a pybullet world from any camera (see the module docstring). Call from one thread.

    All shapes go into one vertex buffer, each vertex in its link's frame; one draw call renders the
    scene with the links' poses (read from pybullet every frame) in a small float texture. Shapes and
    their colours are read once, when the renderer is built: build it after the world."""

    def __init__(self, client):
        try:
            import moderngl
        except ImportError as err:
            raise ConfigError(f"render_gl: moderngl is not installed ({err}); use another renderer") from None
        self._client = client
        previous = _current_egl()
        try:
            self.ctx = moderngl.create_standalone_context(backend="egl")
        except Exception as err:  # noqa: BLE001 - glcontext raises plain Exceptions
            raise ConfigError(f"render_gl: no headless EGL OpenGL 3.3 context ({err})") from None
        finally:
            _restore_egl(previous)
        with self._current():
            self._program = self.ctx.program(vertex_shader=VERTEX_SHADER, fragment_shader=FRAGMENT_SHADER)
            self._build()
        self._targets: dict[tuple[int, int], object] = {}

    @contextlib.contextmanager
    def _current(self):
        """Our context current inside, whatever context was current before (pybullet's) afterwards."""
        previous = _current_egl()
        try:
            with self.ctx:
                yield
        finally:
            _restore_egl(previous)

    def _texture_images(self, textures: list[int]) -> np.ndarray:
        """(layers, H, W, 4) uint8 RGBA (llvmpipe samples 4-byte texels much faster than 3-byte ones): white,
        then each texture, resized to the largest one's size."""
        import cv2

        images = []
        for tex in textures:
            path = self._client.texture_files.get(tex)
            img = cv2.imread(path, cv2.IMREAD_COLOR) if path else None
            if img is None:
                raise ConfigError(f"render_gl: texture {tex} ({path}) cannot be read")
            images.append(cv2.cvtColor(img[::-1], cv2.COLOR_BGR2RGBA))  # pybullet uploads textures bottom row first
        h = max([img.shape[0] for img in images], default=1)
        w = max([img.shape[1] for img in images], default=1)
        layers = [np.full((h, w, 4), 255, np.uint8)]
        layers += [img if img.shape[:2] == (h, w) else cv2.resize(img, (w, h), interpolation=cv2.INTER_LINEAR)
                   for img in images]
        return np.ascontiguousarray(np.stack(layers))

    def _build(self) -> None:
        c = self._client
        frames: dict[tuple[int, int], int] = {}
        textures: list[int] = []
        parts = []
        for b in range(c.getNumBodies()):
            body = c.getBodyUniqueId(b)
            for data in c.getVisualShapeData(body):
                link, geom, dims, mesh_file = data[1], data[2], data[3], data[4]
                if geom == GEOM_BOX:
                    mesh = box_mesh(dims)
                elif geom in (GEOM_CYLINDER, GEOM_CAPSULE):
                    mesh = cylinder_mesh(dims[0], dims[1], capsule=geom == GEOM_CAPSULE)
                elif geom == GEOM_SPHERE:
                    mesh = sphere_mesh(dims[0])
                elif geom == GEOM_MESH:
                    mesh = obj_mesh(mesh_file.decode(), dims)
                else:
                    continue  # planes and heightfields: the simulator makes none
                verts, normals, uvs, tris = mesh
                local = _pose(data[5], data[6])
                verts = verts @ local[:3, :3].T + local[:3, 3]
                normals = normals @ local[:3, :3].T
                frame = frames.setdefault((body, link), len(frames))
                tex = c.shape_textures.get((body, link))
                if tex is not None and tex not in textures:
                    textures.append(tex)
                layer = 0 if tex is None else 1 + textures.index(tex)
                colour = c.shape_colours.get((body, link), tuple(data[7]))
                if colour[3] == 0.0:
                    continue  # pybullet's renderer discards fully transparent shapes
                n = len(verts)
                floats = np.hstack([verts, normals, uvs, np.tile(colour, (n, 1))]).astype("f4")
                ints = np.tile(np.array([frame, body, layer], "i4"), (n, 1))
                record = np.empty((n, 15), "f4")
                record[:, :12] = floats
                record[:, 12:] = ints.view("f4")
                parts.append((float(np.ptp(verts, axis=0).max()), layer, record, tris))
        images = self._texture_images(textures)
        # the shapes that need mipmaps first, then the rest; each group small shapes first: what hides the
        # large ones (floor, backdrop) is then drawn before them, and the depth test skips shading their
        # hidden pixels
        mipmapped = [layer > 0 and extent / images.shape[2] < MAGNIFIED_TEXEL_M for extent, layer, _, _ in parts]
        offset, records, indices = 0, [], []
        for k in sorted(range(len(parts)), key=lambda k: (not mipmapped[k], parts[k][0], k)):
            records.append(parts[k][2])
            indices.append(np.asarray(parts[k][3], "i4") + offset)
            offset += len(parts[k][2])
        self._mipmapped_indices = sum(np.size(tris) for (_, _, _, tris), m in zip(parts, mipmapped) if m)  # drawn first
        self._indices = sum(i.size for i in indices)
        vbo = self.ctx.buffer(np.vstack(records).tobytes())
        ibo = self.ctx.buffer(np.vstack(indices).tobytes())
        self._vao = self.ctx.vertex_array(
            self._program, [(vbo, "3f 3f 2f 4f 1i 1i 1i", "in_position", "in_normal", "in_uv", "in_colour",
                             "in_frame", "in_body", "in_layer")], index_buffer=ibo)
        self._frames = list(frames)
        self._links = {}
        for body, link in self._frames:
            if link >= 0:
                self._links.setdefault(body, []).append(link)
        self._bodies = sorted({body for body, _ in self._frames})
        self._frame_texture = self.ctx.texture((4, len(self._frames)), 4, dtype="f4")
        self._frame_texture.filter = (self.ctx.NEAREST, self.ctx.NEAREST)
        self._textures = self.ctx.texture_array((images.shape[2], images.shape[1], images.shape[0]), 4,
                                                images.tobytes())
        self._textures.build_mipmaps()
        linear = self.ctx.LINEAR
        self._samplers = [self.ctx.sampler(filter=f, texture=self._textures)  # trilinear, bilinear
                          for f in ((self.ctx.LINEAR_MIPMAP_LINEAR, linear), (linear, linear))]
        self._program["frames"].value = 0
        self._program["textures"].value = 1

    def _frame_poses(self) -> np.ndarray:
        """(frames, 4, 4) world poses of the shapes' frames, those pybullet's visual frames refer to: a link's
        URDF frame (getLinkState's worldLinkFrame), a base's pose (getBasePositionAndOrientation)."""
        cid = self._client._client  # pybullet's own functions: BulletClient's per-call wrapping costs ~0.4 ms a frame
        pos, orn = {}, {}
        for body in self._bodies:
            pos[(body, -1)], orn[(body, -1)] = pybullet.getBasePositionAndOrientation(body, physicsClientId=cid)
            links = self._links.get(body)
            if links:
                states = pybullet.getLinkStates(body, links, computeForwardKinematics=1, physicsClientId=cid)
                for link, state in zip(links, states):
                    pos[(body, link)], orn[(body, link)] = state[4], state[5]
        poses = np.zeros((len(self._frames), 4, 4))
        poses[:, :3, :3] = _quat_matrices(np.array([orn[f] for f in self._frames]))
        poses[:, :3, 3] = [pos[f] for f in self._frames]
        poses[:, 3, 3] = 1.0
        return poses

    def _target(self, width: int, height: int):
        key = (width, height)
        if key not in self._targets:
            colour = self.ctx.renderbuffer((width, height), 4)
            body = self.ctx.renderbuffer((width, height), 1, dtype="i4")
            inverse_z = self.ctx.renderbuffer((width, height), 1, dtype="f4")
            depth = self.ctx.depth_renderbuffer((width, height))
            # the colour and the ids are cleared to different values, through framebuffers of their own
            self._targets[key] = (self.ctx.framebuffer([colour, body, inverse_z], depth),
                                  self.ctx.framebuffer([colour], depth), self.ctx.framebuffer([body, inverse_z]))
        return self._targets[key]

    def render(self, view, proj, width: int, height: int, light_direction, segmentation: bool = True):
        """(rgb uint8 HxWx3, depth float32 HxW along the optical axis (inf = nothing), body id int32 HxW
        (-1 = nothing) or None) for OpenGL ``view`` and ``proj`` matrices given as getCameraImage takes
        them (16 values each, column-major)."""
        import cv2
        import moderngl

        view = np.asarray(view, float).reshape(4, 4).T
        proj = np.asarray(proj, float).reshape(4, 4).T
        # columns of each pose, frame by frame: texel (column k, row frame)
        frames = np.ascontiguousarray(self._frame_poses().transpose(0, 2, 1), "f4")
        flip = np.diag([1.0, -1.0, 1.0, 1.0])  # draw upside down, so rows read back top first as images are
        prog = self._program
        with self._current():
            fbo, colour_fbo, id_fbo = self._target(width, height)
            colour_fbo.clear(*BACKGROUND, 1.0, depth=1.0)
            id_fbo.clear(0.0, 0.0, 0.0, 0.0)  # body 0 = id -1, 1/z 0 = depth inf
            fbo.use()
            self.ctx.enable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
            self.ctx.front_face = "cw"  # the flip above mirrors the winding
            self._frame_texture.write(frames.tobytes())
            self._frame_texture.use(0)
            prog["view_proj"].write((flip @ proj @ view).T.astype("f4").tobytes())
            light = np.asarray(light_direction, float)
            prog["light"].value = tuple(float(x) for x in light / np.linalg.norm(light))
            prog["camera_position"].value = tuple(float(x) for x in np.linalg.inv(view)[:3, 3])
            split = self._mipmapped_indices
            trilinear, bilinear = self._samplers
            for sampler, first, count in ((trilinear, 0, split), (bilinear, split, self._indices - split)):
                if count:
                    sampler.use(1)
                    self._vao.render(moderngl.TRIANGLES, vertices=count, first=first)
            rgba = np.empty((height, width, 4), np.uint8)  # Mesa reads 4-byte pixels ~7x faster than 3-byte ones
            fbo.read_into(rgba, components=4, attachment=0)
            depth = np.empty((height, width), np.float32)
            fbo.read_into(depth, components=1, attachment=2, dtype="f4")
            seg = None
            if segmentation:
                seg = np.empty((height, width), np.int32)
                fbo.read_into(seg, components=1, attachment=1, dtype="i4")
                seg -= 1
        with np.errstate(divide="ignore"):
            np.reciprocal(depth, out=depth)
        return cv2.cvtColor(rgba, cv2.COLOR_RGBA2RGB), depth, seg

    def release(self) -> None:
        self.ctx.release()
