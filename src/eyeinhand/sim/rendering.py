"""Rendering of the pybullet world: the hand camera's images, its exposure and noise, segmentation masks.

The only module that calls pybullet's ``getCameraImage``. :func:`load_renderer` picks the renderer
(pybullet's EGL plugin when it loads, which must happen before any body exists, else ER_TINY_RENDERER;
or ``gl``, our own OpenGL renderer of the same world, :mod:`eyeinhand.sim.render_gl`, built at the first
frame once the bodies exist); :class:`Renderer` renders a :class:`~eyeinhand.sim.world.World` through a
pinhole camera at any optical-frame pose (z forward, x right, y down) with the scene's lighting, returns
depth as the z coordinate in that frame (``inf`` where nothing was hit), applies exposure gain and
sensor noise, and counts how much of a fruit is visible against a second world holding the fruit alone.
"""
from __future__ import annotations

import pkgutil

import numpy as np

from eyeinhand.camera.model import PinholeCamera
from eyeinhand.errors import ConfigError
from eyeinhand.sim.scene import Lighting
from eyeinhand.sim.world import World, mesh_body


def load_renderer(pb, client, wanted: str) -> tuple[str, int]:
    """('egl', 'tiny' or 'gl', pybullet renderer flag) for ``wanted`` ('auto', 'egl', 'tiny' or 'gl').

    Loads the EGL plugin into ``client``; call it before the first body is created. ``gl`` loads no
    plugin; its flag is ER_TINY_RENDERER, which only the fruit-alone world then uses."""
    if wanted == "gl":
        return "gl", pb.ER_TINY_RENDERER
    if wanted in ("auto", "egl"):
        loader = pkgutil.get_loader("eglRenderer")
        plugin = client.loadPlugin(loader.get_filename(), "_eglRendererPlugin") if loader is not None else -1
        if plugin >= 0:
            return "egl", pb.ER_BULLET_HARDWARE_OPENGL
        if wanted == "egl":
            raise ConfigError("baxter_sim: renderer 'egl' requested but pybullet's eglRenderer plugin did not "
                              "load (use renderer: auto or tiny)")
    return "tiny", pb.ER_TINY_RENDERER


def light_parameters(lighting: Lighting, seed: int) -> dict:
    """getCameraImage's light keywords for a scene's lighting, jittered with the scene ``seed``."""
    rng = np.random.default_rng(seed + 1000)
    j = lighting.jitter
    direction = np.asarray(lighting.direction, float) / np.linalg.norm(lighting.direction)
    direction = direction + rng.normal(0, j, 3) if j else direction
    scale = (1.0 + rng.uniform(-j, j)) if j else 1.0
    return {"lightDirection": [float(v) for v in direction / np.linalg.norm(direction)],
            "lightColor": [float(v) for v in lighting.colour],
            "lightAmbientCoeff": lighting.ambient * scale, "lightDiffuseCoeff": lighting.diffuse * scale,
            "lightSpecularCoeff": lighting.specular, "shadow": int(lighting.shadows)}


class Renderer:
    """Images of ``world`` (in pybullet ``client``) with the renderer ``flag`` from :func:`load_renderer`.

    ``near_m``/``far_m`` are the clipping planes, ``reference_exposure_ms`` the exposure at which
    brightness is as rendered, ``noise_seed`` seeds the sensor noise."""

    def __init__(self, pb, client, name: str, flag: int, world: World, near_m: float, far_m: float,
                 reference_exposure_ms: float, noise_seed: int):
        self._pb, self._p, self.name, self._flag, self.world = pb, client, name, flag, world
        self.near_m, self.far_m = near_m, far_m
        self.reference_exposure_ms = reference_exposure_ms
        self._light = light_parameters(world.scene.lighting, world.scene.seed)
        self._rng = np.random.default_rng(noise_seed)
        self._noise_bank = None
        self._noise_bank_std = None
        self._alone_client = None   # a second world with each fruit alone, for visible fractions
        self._alone_bodies: list[int] = []
        self._gl = None             # the GLRenderer of renderer 'gl', made at the first frame

    # --- images -------------------------------------------------------------------------------------
    def _matrices(self, pose: np.ndarray, camera: PinholeCamera):
        gl = pose @ np.diag([1.0, -1.0, -1.0, 1.0])
        view = np.linalg.inv(gl)
        w, h, n, f = camera.width, camera.height, self.near_m, self.far_m
        # pixel centres at integer (u, v) as in camera_info / OpenCV; OpenGL puts them at half-integers
        cx, cy = camera.cx + 0.5, camera.cy + 0.5
        proj = np.array([[2 * camera.fx / w, 0, 1 - 2 * cx / w, 0],
                         [0, 2 * camera.fy / h, 2 * cy / h - 1, 0],
                         [0, 0, -(f + n) / (f - n), -2 * f * n / (f - n)],
                         [0, 0, -1, 0]])
        return view.T.ravel().tolist(), proj.T.ravel().tolist()

    def _capture(self, client, flag: int, pose: np.ndarray, camera: PinholeCamera, segmentation: bool):
        view, proj = self._matrices(pose, camera)
        flags = 0 if segmentation else self._pb.ER_NO_SEGMENTATION_MASK
        out = client.getCameraImage(camera.width, camera.height, view, proj, renderer=flag, flags=flags,
                                    **self._light)
        rgba = np.asarray(out[2], dtype=np.uint8).reshape(camera.height, camera.width, 4)
        zbuf = np.asarray(out[3], dtype=np.float32).reshape(camera.height, camera.width)
        seg = np.asarray(out[4], dtype=np.int32).reshape(camera.height, camera.width) if segmentation else None
        n, f = self.near_m, self.far_m
        with np.errstate(divide="ignore"):
            depth = np.float32(f * n) / (np.float32(f) - np.float32(f - n) * zbuf)
        depth[zbuf >= 1.0] = np.inf
        return rgba[..., :3].copy(), depth, seg

    def render(self, pose: np.ndarray, camera: PinholeCamera, segmentation: bool = True):
        """(rgb uint8 HxWx3, depth float32 HxW m, segmentation int32 HxW body ids or None) from optical
        pose ``pose`` (4x4 in base), without exposure or noise."""
        if self.name == "gl":
            from eyeinhand.sim.render_gl import GLRenderer  # moderngl only when it is used

            self._gl = self._gl or GLRenderer(self._p)
            view, proj = self._matrices(pose, camera)
            return self._gl.render(view, proj, camera.width, camera.height, self._light["lightDirection"],
                                   segmentation)
        return self._capture(self._p, self._flag, pose, camera, segmentation)

    # --- camera effects -----------------------------------------------------------------------------
    def _noise_frame(self, shape, noise_std: float) -> np.ndarray:
        """Gaussian noise (int16, in grey levels) for one frame: a random slice of a bank of frames."""
        size = int(np.prod(shape))
        bank = self._noise_bank
        if bank is None or self._noise_bank_std != noise_std or bank.size < 2 * size:
            bank = np.rint(self._rng.normal(0.0, noise_std * 255.0, 6 * size)).astype(np.int16)
            self._noise_bank, self._noise_bank_std = bank, noise_std
        start = int(self._rng.integers(0, bank.size - size))
        return bank[start:start + size].reshape(shape)

    def effects(self, rgb: np.ndarray, exposure_ms: float, noise_std: float, colour_gains=(1.0, 1.0, 1.0)) \
            -> np.ndarray:
        """Exposure gain x per-channel ``colour_gains`` (the light's level and colour: the shading is linear in
        it; saturating) and additive sensor noise (std, fraction of full scale) on ``rgb``."""
        import cv2

        gain = np.asarray(colour_gains, np.float32) * np.float32(exposure_ms / self.reference_exposure_ms)
        if not np.all(gain == 1.0):
            # one look-up per channel: each level's product, rounded and saturated, in the float32 of the gain
            levels = np.arange(256, dtype=np.int16)[:, None]
            table = np.minimum(np.rint(levels * gain), 255).astype(np.uint8)
            rgb = cv2.LUT(rgb, table.reshape(256, 1, 3))
        if noise_std <= 0:
            return rgb
        img = rgb.astype(np.int16)
        img += self._noise_frame(img.shape, noise_std)
        np.clip(img, 0, 255, out=img)
        return img.astype(np.uint8)

    # --- segmentation ---------------------------------------------------------------------------------
    def _fruit_alone_pixels(self, pose: np.ndarray, camera: PinholeCamera, index: int) -> int:
        """Pixels fruit ``index`` would cover with nothing in front of it (a second pybullet world)."""
        pb, world = self._pb, self.world
        if self._alone_client is None:
            from pybullet_utils import bullet_client

            self._alone_client = bullet_client.BulletClient(connection_mode=pb.DIRECT)
            self._alone_bodies = [mesh_body(pb, self._alone_client, mesh, (1, 0, 0, 1), world.folder, (0, 0, -100))
                                  for mesh in world.fruit_meshes]
        body = self._alone_bodies[index]
        self._alone_client.resetBasePositionAndOrientation(body, world.fruit_position(index).tolist(), [0, 0, 0, 1])
        _, _, seg = self._capture(self._alone_client, pb.ER_TINY_RENDERER, pose, camera, True)  # one mesh: cheap
        self._alone_client.resetBasePositionAndOrientation(body, [0, 0, -100], [0, 0, 0, 1])
        return int(np.count_nonzero(seg == body))

    def visible_fraction(self, pose: np.ndarray, camera: PinholeCamera, index: int,
                         seg: np.ndarray) -> tuple[float, bool]:
        """(visible pixels of fruit ``index`` in the segmentation ``seg`` rendered from ``pose`` / pixels it
        would cover unoccluded, whether any part of it projects into the image)."""
        visible = int(np.count_nonzero(seg == self.world.fruit_bodies[index]))
        alone = self._fruit_alone_pixels(pose, camera, index)
        if alone == 0:
            return 0.0, False
        return float(min(1.0, visible / alone)), True

    def close(self) -> None:
        if self._gl is not None:
            self._gl.release()
            self._gl = None
        if self._alone_client is not None:
            try:
                self._alone_client.disconnect()
            except Exception:  # noqa: BLE001 - already disconnected
                pass
            self._alone_client = None
