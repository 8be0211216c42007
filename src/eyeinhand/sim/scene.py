"""Scene files: the artificial sweet-pepper plant in front of the robot, as validated YAML.

``Scene.load(path)`` reads a YAML scene (format documented in ``config/scenes/README.md``) and
returns a :class:`Scene`; every problem raises :class:`~eyeinhand.errors.ConfigError` naming the
field, e.g. ``scene.yaml: fruits[0].diameter_m = 0.3 is outside [0.04, 0.14]``. ``Scene.from_dict``
does the same for a mapping. All positions are in the robot's ``base`` frame (REP 103: x forward,
y left, z up; ``base`` is about 0.92 m above the floor), lengths in metres, angles in degrees.

Sections: ``name``, ``seed``, ``plant`` (stem position and pole), ``leaves`` (seeded generator,
``overrides`` of generated leaves by index, explicit ``extra`` leaves, ``occluders`` placed relative to
a fruit), ``fruits`` (position, diameter, colour, lobes, ``target``), ``lighting``, ``camera`` (noise,
exposure), ``backdrop``, ``events`` (timed pushes of a fruit), ``robot_home`` (informational: a
gripper pose 0.40 m in front of the target fruit, for experiment runners).
"""
from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from eyeinhand.config import CONFIG_DIR, load_yaml
from eyeinhand.errors import ConfigError

DEFAULT_SCENE = CONFIG_DIR / "scenes" / "default.yaml"


class _Fields:
    """Reads typed fields of one mapping, naming ``where.key`` in every error."""

    def __init__(self, data: Any, where: str, known: tuple[str, ...]):
        if data is None:
            data = {}
        if not isinstance(data, dict):
            raise ConfigError(f"{where}: expected a mapping, got {type(data).__name__}")
        extra = sorted(set(map(str, data)) - set(known))
        if extra:
            raise ConfigError(f"{where}: unknown field(s) {', '.join(extra)}; known: {', '.join(known)}")
        self.data, self.where = data, where

    def _name(self, key):
        return f"{self.where}.{key}"

    def number(self, key, default, low=-math.inf, high=math.inf):
        value = self.data.get(key, default)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ConfigError(f"{self._name(key)}: must be a finite number, got {value!r}")
        if not low <= value <= high:
            raise ConfigError(f"{self._name(key)} = {value!r} is outside [{low}, {high}]")
        return float(value)

    def integer(self, key, default, low=-(2**31), high=2**31):
        value = self.data.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{self._name(key)}: must be an integer, got {value!r}")
        if not low <= value <= high:
            raise ConfigError(f"{self._name(key)} = {value!r} is outside [{low}, {high}]")
        return value

    def boolean(self, key, default):
        value = self.data.get(key, default)
        if not isinstance(value, bool):
            raise ConfigError(f"{self._name(key)}: must be true or false, got {value!r}")
        return value

    def string(self, key, default, choices=()):
        value = self.data.get(key, default)
        if not isinstance(value, str):
            raise ConfigError(f"{self._name(key)}: must be a string, got {value!r}")
        if choices and value not in choices:
            raise ConfigError(f"{self._name(key)} = {value!r} is not one of {', '.join(choices)}")
        return value

    def vector(self, key, default, n=3, low=-math.inf, high=math.inf):
        value = self.data.get(key, default)
        if not isinstance(value, (list, tuple)) or len(value) != n or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value):
            raise ConfigError(f"{self._name(key)}: must be a list of {n} finite numbers, got {value!r}")
        if not all(low <= v <= high for v in value):
            raise ConfigError(f"{self._name(key)} = {value!r} has values outside [{low}, {high}]")
        return tuple(float(v) for v in value)

    def items(self, key):
        value = self.data.get(key, [])
        if value is None:
            return []
        if not isinstance(value, list):
            raise ConfigError(f"{self._name(key)}: must be a list, got {type(value).__name__}")
        return value


@dataclass(frozen=True)
class Plant:
    position: tuple        # foot of the stem in base, m
    stem_height_m: float
    stem_radius_m: float
    stem_colour: tuple


@dataclass(frozen=True)
class Leaf:
    """One leaf: a wire petiole from the stem, then a thin curved blade."""

    height_m: float            # attach height on the stem above plant.position
    azimuth_deg: float         # direction of the petiole about base z (0 = +x, towards the robot is 180)
    petiole_length_m: float
    petiole_rise_deg: float    # elevation of the petiole (positive = up)
    length_m: float
    width_m: float
    pitch_deg: float           # elevation of the blade's midrib at its base
    yaw_deg: float             # blade direction relative to the petiole azimuth
    roll_deg: float            # rotation of the blade about its midrib
    droop_per_m: float         # curvature along the midrib, 1/m (positive bends the tip down)
    curl_per_m: float          # curvature across the blade, 1/m (positive folds the edges up)
    colour: tuple


@dataclass(frozen=True)
class Occluder:
    """A leaf blade placed relative to a fruit: centred ``distance_m`` from the fruit centre along the
    direction (``bearing_deg`` about z from +x, ``elevation_deg``), facing the fruit."""

    fruit: int
    bearing_deg: float
    elevation_deg: float
    distance_m: float
    length_m: float
    width_m: float
    curl_per_m: float
    colour: tuple


@dataclass(frozen=True)
class Fruit:
    position: tuple            # centre in base, m
    diameter_m: float
    height_m: float
    colour: tuple
    lobes: int
    lobe_depth: float          # relative depth of the lobes, 0..0.3
    kind: str                  # "red" (ripe) or "green" (unripe), at the scene's visit
    target: bool
    peduncle: bool             # a short green stem from the fruit top to the plant stem
    ripens_at_visit: int = 0   # a green fruit that is red from this visit on (0 = never)


@dataclass(frozen=True)
class Lighting:
    direction: tuple           # towards the light, base frame
    colour: tuple
    ambient: float
    diffuse: float
    specular: float
    shadows: bool
    jitter: float              # random perturbation of direction and intensities, seeded by scene.seed


@dataclass(frozen=True)
class CameraEffects:
    noise_std: float | None    # None = the baxter_sim config's default
    exposure_ms: float | None
    colour_gains: tuple = (1.0, 1.0, 1.0)  # per-channel (R, G, B) gains: a dimmer or coloured light


@dataclass(frozen=True)
class Event:
    """Push a fruit by ``offset_m`` over ``duration_s``, ``delay_s`` after ``after_state`` is entered
    (the application control node's state name) or at sim time ``delay_s`` when ``after_state`` is ''.
    With ``within_m`` > 0 the delay counts from the first moment after that at which the hand camera is
    within ``within_m`` of the fruit centre (a push during the approach, whatever the strategy's timing)."""

    kind: str
    fruit: int
    offset_m: tuple
    after_state: str
    delay_s: float
    duration_s: float
    within_m: float = 0.0


@dataclass(frozen=True)
class Scene:
    name: str
    seed: int
    plant: Plant
    leaves: tuple
    occluders: tuple
    fruits: tuple
    lighting: Lighting
    camera: CameraEffects
    backdrop: bool
    floor_z_m: float
    events: tuple
    robot_home: tuple | None
    source: str = field(default="<dict>", compare=False)
    visit: int = 1                 # which visit to the plant this is (fruits ripen by ripens_at_visit)
    harvested: tuple = ()          # indices of the fruits harvested on earlier visits (absent from the plant)
    seeds: dict = field(default_factory=dict, compare=False)  # informational: named seed sets (train, test)

    @property
    def target_index(self) -> int:
        for i, f in enumerate(self.fruits):
            if f.target:
                return i
        return 0

    @classmethod
    def load(cls, path: str | Path | None = None) -> Scene:
        """Read and validate a scene YAML file (``None`` = config/scenes/default.yaml)."""
        path = Path(path) if path else DEFAULT_SCENE
        return cls.from_dict(load_yaml(path), source=path.name)

    @classmethod
    def from_dict(cls, data: dict, source: str = "scene") -> Scene:
        data = copy.deepcopy(data)
        top = _Fields(data, source, ("name", "seed", "plant", "leaves", "fruits", "lighting", "camera", "backdrop",
                                     "floor_z_m", "events", "robot_home", "description", "generate", "visit",
                                     "harvested", "seeds"))
        seed = top.integer("seed", 0, 0)
        visit = top.integer("visit", 1, 1, 100)
        p = _Fields(data.get("plant"), f"{source}: plant", ("position", "stem_height_m", "stem_radius_m",
                                                              "stem_colour"))
        if "position" not in p.data:
            raise ConfigError(f"{source}: plant.position is required ([x, y, z] of the stem foot in base, m)")
        plant = Plant(p.vector("position", None, 3, -5, 5), p.number("stem_height_m", 1.6, 0.2, 4.0),
                      p.number("stem_radius_m", 0.008, 0.002, 0.05),
                      p.vector("stem_colour", (0.55, 0.40, 0.26), 3, 0, 1))
        entries = top.items("fruits")
        if data.get("generate") is not None:
            generated = _generated(data["generate"], f"{source}: generate", seed, plant)
            if not any(isinstance(e, dict) and e.get("target") for e in entries):
                next(g for g in generated if g["kind"] == "red")["target"] = True  # the ground truth's fruit
            entries = list(entries) + generated
        fruits = tuple(_fruit(f, f"{source}: fruits[{i}]", visit) for i, f in enumerate(entries))
        harvested = tuple(sorted(set(top.items("harvested"))))
        if not all(isinstance(i, int) and not isinstance(i, bool) and 0 <= i < len(fruits) for i in harvested):
            raise ConfigError(f"{source}: harvested must list fruit indices in [0, {len(fruits) - 1}], "
                              f"got {list(harvested)}")
        if not fruits:
            raise ConfigError(f"{source}: fruits must list at least one fruit")
        seeds = _seed_sets(data.get("seeds"), f"{source}: seeds")
        if sum(f.target for f in fruits) > 1:
            raise ConfigError(f"{source}: fruits: at most one fruit may have target: true")
        leaves, occluders = _leaves(data.get("leaves"), f"{source}: leaves", seed, plant, len(fruits))
        lg = _Fields(data.get("lighting"), f"{source}: lighting",
                     ("direction", "colour", "ambient", "diffuse", "specular", "shadows", "jitter"))
        direction = lg.vector("direction", (-0.6, -0.3, 1.0), 3)
        if math.hypot(*direction) < 1e-6:
            raise ConfigError(f"{source}: lighting.direction must not be zero")
        lighting = Lighting(direction, lg.vector("colour", (1.0, 1.0, 1.0), 3, 0, 2), lg.number("ambient", 0.55, 0, 2),
                            lg.number("diffuse", 0.55, 0, 2), lg.number("specular", 0.1, 0, 2),
                            lg.boolean("shadows", False), lg.number("jitter", 0.0, 0, 1))
        cam = _Fields(data.get("camera"), f"{source}: camera", ("noise_std", "exposure_ms", "colour_gains"))
        camera = CameraEffects(cam.number("noise_std", 0.0, 0, 0.5) if "noise_std" in cam.data else None,
                               cam.number("exposure_ms", 50.0, 0.1, 1000) if "exposure_ms" in cam.data else None,
                               cam.vector("colour_gains", (1.0, 1.0, 1.0), 3, 0, 4))
        events = tuple(_event(e, f"{source}: events[{i}]", len(fruits)) for i, e in enumerate(top.items("events")))
        home = None
        if data.get("robot_home") is not None:
            home = top.vector("robot_home", None, 7)
            if abs(math.sqrt(sum(v * v for v in home[3:])) - 1.0) > 1e-3:
                raise ConfigError(f"{source}: robot_home quaternion (last 4 values) must be normalised")
        return cls(top.string("name", Path(source).stem), seed, plant, leaves, occluders, fruits, lighting, camera,
                   top.boolean("backdrop", True), top.number("floor_z_m", -0.92, -3, 1), events, home, source,
                   visit, harvested, seeds)


def _seed_sets(data, where) -> dict:
    """``seeds``: named lists of seeds (e.g. train, test) of a seeded scene."""
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: expected a mapping of named seed lists, got {type(data).__name__}")
    for name, values in data.items():
        if not isinstance(values, list) or not all(isinstance(v, int) and not isinstance(v, bool) and v >= 0
                                                   for v in values):
            raise ConfigError(f"{where}.{name}: must be a list of seeds (integers >= 0), got {values!r}")
    return {str(k): list(v) for k, v in data.items()}


def _generated(data, where, seed: int, plant: Plant) -> list[dict]:
    """The fruit entries of a ``generate`` section (:mod:`eyeinhand.sim.plant_generator`), seeded by ``seed``."""
    from eyeinhand.sim.plant_generator import GENERATE_DEFAULTS, generate_fruits

    f = _Fields(data, where, tuple(GENERATE_DEFAULTS))
    settings = {}
    for key, (default, low, high) in GENERATE_DEFAULTS.items():
        if isinstance(default, tuple):
            pair = f.vector(key, default, 2, low, high)
            if pair[0] > pair[1]:
                raise ConfigError(f"{where}.{key}: the first value must not exceed the second")
            settings[key] = pair
        else:
            settings[key] = f.number(key, default, low, high)
    return generate_fruits(settings, seed, plant.position, plant.stem_radius_m)


RED = (0.62, 0.05, 0.04)
GREEN = (0.16, 0.36, 0.07)


def _fruit(data, where, visit: int = 1) -> Fruit:
    f = _Fields(data, where, ("position", "diameter_m", "height_m", "colour", "lobes", "lobe_depth", "kind",
                              "target", "peduncle", "ripens_at_visit"))
    if "position" not in f.data:
        raise ConfigError(f"{where}.position is required ([x, y, z] of the fruit centre in base, m)")
    kind = f.string("kind", "red", ("red", "green"))
    ripens = f.integer("ripens_at_visit", 0, 0, 100)
    if ripens and kind != "green":
        raise ConfigError(f"{where}.ripens_at_visit: only a green fruit ripens (kind is {kind})")
    if ripens and visit >= ripens:
        kind = "red"
        colour = RED  # the ripe colour replaces any given one
    else:
        colour = f.vector("colour", RED if kind == "red" else GREEN, 3, 0, 1)
    diameter = f.number("diameter_m", 0.09, 0.04, 0.14)
    return Fruit(f.vector("position", None, 3, -5, 5), diameter, f.number("height_m", diameter, 0.04, 0.16),
                 colour, f.integer("lobes", 4, 0, 6), f.number("lobe_depth", 0.08, 0, 0.3),
                 kind, f.boolean("target", False), f.boolean("peduncle", True), ripens)


_LEAF_KEYS = ("height_m", "azimuth_deg", "petiole_length_m", "petiole_rise_deg", "length_m", "width_m", "pitch_deg",
              "yaw_deg", "roll_deg", "droop_per_m", "curl_per_m", "colour")


def _leaf(data, where, base: dict) -> Leaf:
    f = _Fields(data, where, _LEAF_KEYS + ("index",))
    return Leaf(f.number("height_m", base["height_m"], 0.0, 4.0), f.number("azimuth_deg", base["azimuth_deg"],
                                                                               -720, 720),
                f.number("petiole_length_m", base["petiole_length_m"], 0.0, 0.3),
                f.number("petiole_rise_deg", base["petiole_rise_deg"], -90, 90),
                f.number("length_m", base["length_m"], 0.02, 0.5), f.number("width_m", base["width_m"], 0.01, 0.3),
                f.number("pitch_deg", base["pitch_deg"], -90, 90), f.number("yaw_deg", base["yaw_deg"], -180, 180),
                f.number("roll_deg", base["roll_deg"], -180, 180),
                f.number("droop_per_m", base["droop_per_m"], -20, 20),
                f.number("curl_per_m", base["curl_per_m"], -40, 40), f.vector("colour", base["colour"], 3, 0, 1))


def _leaves(data, where, seed, plant: Plant, n_fruits: int):
    import numpy as np

    f = _Fields(data, where, ("count", "seed", "height_range_m", "length_range_m", "width_range_m", "colour",
                              "colour_jitter", "overrides", "extra", "occluders"))
    count = f.integer("count", 10, 0, 200)
    rng = np.random.default_rng(f.integer("seed", seed, 0))
    low, high = f.vector("height_range_m", (0.3, min(1.5, plant.stem_height_m)), 2, 0, 4)
    if low > high:
        raise ConfigError(f"{where}.height_range_m: the first value must not exceed the second")
    lmin, lmax = f.vector("length_range_m", (0.14, 0.24), 2, 0.02, 0.5)
    wmin, wmax = f.vector("width_range_m", (0.07, 0.12), 2, 0.01, 0.3)
    colour = f.vector("colour", (0.13, 0.34, 0.08), 3, 0, 1)
    jitter = f.number("colour_jitter", 0.04, 0, 0.3)
    generated = []
    golden = 137.50776
    for i in range(count):
        c = np.clip(np.array(colour) + rng.normal(0, jitter, 3), 0, 1)
        generated.append({
            "height_m": float(low + (high - low) * (i + rng.uniform(0.2, 0.8)) / max(count, 1)),
            "azimuth_deg": float((i * golden + rng.uniform(-20, 20)) % 360),
            "petiole_length_m": float(rng.uniform(0.04, 0.08)), "petiole_rise_deg": float(rng.uniform(10, 35)),
            "length_m": float(rng.uniform(lmin, lmax)), "width_m": float(rng.uniform(wmin, wmax)),
            "pitch_deg": float(rng.uniform(-10, 15)), "yaw_deg": float(rng.uniform(-15, 15)),
            "roll_deg": float(rng.uniform(-20, 20)), "droop_per_m": float(rng.uniform(2, 6)),
            "curl_per_m": float(rng.uniform(4, 12)), "colour": tuple(float(v) for v in c)})
    for k, o in enumerate(f.items("overrides")):
        w = f"{where}.overrides[{k}]"
        if not isinstance(o, dict) or "index" not in o:
            raise ConfigError(f"{w}: needs 'index' (which generated leaf to change, 0..{count - 1})")
        idx = o["index"]
        if isinstance(idx, bool) or not isinstance(idx, int) or not 0 <= idx < count:
            raise ConfigError(f"{w}.index = {idx!r} is outside [0, {count - 1}]")
        generated[idx] = {**generated[idx], **{key: o[key] for key in o if key != "index"}}
        _leaf(generated[idx], w, generated[idx])  # validate the merged values, naming the override
    leaves = [_leaf(g, f"{where}[{i}]", g) for i, g in enumerate(generated)]
    default = {"height_m": 0.8, "azimuth_deg": 0.0, "petiole_length_m": 0.06, "petiole_rise_deg": 20.0,
               "length_m": 0.2, "width_m": 0.1, "pitch_deg": 0.0, "yaw_deg": 0.0, "roll_deg": 0.0,
               "droop_per_m": 4.0, "curl_per_m": 8.0, "colour": colour}
    leaves += [_leaf(e, f"{where}.extra[{k}]", default) for k, e in enumerate(f.items("extra"))]
    occluders = []
    for k, o in enumerate(f.items("occluders")):
        w = f"{where}.occluders[{k}]"
        g = _Fields(o, w, ("fruit", "bearing_deg", "elevation_deg", "distance_m", "length_m", "width_m",
                           "curl_per_m", "colour"))
        fruit = g.integer("fruit", 0, 0)
        if fruit >= n_fruits:
            raise ConfigError(f"{w}.fruit = {fruit} is outside [0, {n_fruits - 1}]")
        occluders.append(Occluder(fruit, g.number("bearing_deg", 180.0, -720, 720),
                                  g.number("elevation_deg", 0.0, -89, 89), g.number("distance_m", 0.07, 0.03, 0.5),
                                  g.number("length_m", 0.18, 0.02, 0.5), g.number("width_m", 0.11, 0.01, 0.3),
                                  g.number("curl_per_m", 6.0, -40, 40), g.vector("colour", colour, 3, 0, 1)))
    return tuple(leaves), tuple(occluders)


def _event(data, where, n_fruits) -> Event:
    f = _Fields(data, where, ("type", "fruit", "offset_m", "after_state", "delay_s", "duration_s", "within_m"))
    kind = f.string("type", "push_fruit", ("push_fruit",))
    fruit = f.integer("fruit", 0, 0)
    if fruit >= n_fruits:
        raise ConfigError(f"{where}.fruit = {fruit} is outside [0, {n_fruits - 1}]")
    if "offset_m" not in f.data:
        raise ConfigError(f"{where}.offset_m is required ([dx, dy, dz] in base, m)")
    return Event(kind, fruit, f.vector("offset_m", None, 3, -0.5, 0.5), f.string("after_state", "VisualServo"),
                 f.number("delay_s", 0.0, 0, 3600), f.number("duration_s", 0.3, 0, 60),
                 f.number("within_m", 0.0, 0, 5))
