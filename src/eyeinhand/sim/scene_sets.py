"""Scene sets drawn from seeds: variants of shipped scenes under other light (config/scenes/sets/NAME.yaml).

A set file names, per split (``training``, ``test``), the scene files it varies (globs under
config/scenes/) and its seeds, and the ranges the variants are drawn from. Seed ``s`` takes scene
``s mod N`` of the split's N scenes (sorted) and cast ``(s + s // C) mod C`` of the C colour casts (sorted
by name; consecutive seeds so spread the casts evenly over the scenes and their occlusion levels), and
draws, with ``numpy.random.default_rng(s)``, a light level, an exposure and a sensor noise; the variant
is that scene with
``camera.colour_gains`` = cast x level, ``camera.exposure_ms`` and ``camera.noise_std`` (the camera
effects of config/scenes/README.md, which every renderer honours), named ``<scene>_<set>_s<seed>``.

``python -m eyeinhand.sim.scene_sets NAME SPLIT OUT_DIR`` writes the split's scene files and prints a
line per variant.
"""
from __future__ import annotations

import glob
import sys
from pathlib import Path

import numpy as np
import yaml

from eyeinhand import config
from eyeinhand.config import CONFIG_DIR, Param, load_yaml
from eyeinhand.errors import ConfigError, EyeInHandError

SCENES_DIR = CONFIG_DIR / "scenes"
SETS_DIR = SCENES_DIR / "sets"
SPLITS = ("training", "test")

SPEC = [
    Param("training", dict, "scenes (globs under config/scenes/) and seeds of the training split"),
    Param("test", dict, "scenes and seeds of the test split"),
    Param("light_level", list, "[low, high] relative light level, drawn uniformly (1 = the scenes' own)"),
    Param("casts", dict, "colour casts by name: per-channel (R, G, B) gains, one drawn per seed"),
    Param("exposure_ms", list, "[low, high] camera exposure, drawn uniformly, ms"),
    Param("noise_std", list, "[low, high] sensor noise, drawn uniformly, fraction of full scale"),
]


def load_set(name: str) -> dict:
    """config/scenes/sets/NAME.yaml, checked (ConfigError names what is wrong)."""
    path = SETS_DIR / f"{name}.yaml"
    if not path.is_file():
        known = ", ".join(sorted(p.stem for p in SETS_DIR.glob("*.yaml")))
        raise ConfigError(f"no scene set {name!r} (known: {known})")
    cfg = config.check(SPEC, load_yaml(path), where=str(path.relative_to(CONFIG_DIR.parent)))
    for split in SPLITS:
        part = cfg[split]
        if not isinstance(part.get("scenes"), list) or not isinstance(part.get("seeds"), list) or not part["seeds"]:
            raise ConfigError(f"{path.name}: {split} needs a list of scene globs and a non-empty list of seeds")
    for key in ("light_level", "exposure_ms", "noise_std"):
        if len(cfg[key]) != 2 or cfg[key][0] > cfg[key][1]:
            raise ConfigError(f"{path.name}: {key} must be [low, high]")
    if not cfg["casts"] or any(len(g) != 3 for g in cfg["casts"].values()):
        raise ConfigError(f"{path.name}: casts must map names to [R, G, B] gains")
    return cfg


def split_scenes(cfg: dict, split: str) -> list[Path]:
    """The scene files of ``split``, sorted."""
    files = sorted({Path(p) for pattern in cfg[split]["scenes"] for p in glob.glob(str(SCENES_DIR / pattern))})
    if not files:
        raise ConfigError(f"scene set: no scene files match {split} scenes {cfg[split]['scenes']}")
    return files


def draw(cfg: dict, seed: int) -> dict:
    """The light of variant ``seed``: {'cast', 'light_level', 'exposure_ms', 'noise_std', 'colour_gains'}."""
    rng = np.random.default_rng(seed)
    names = sorted(cfg["casts"])
    cast = names[(seed + seed // len(names)) % len(names)]
    level = float(rng.uniform(*cfg["light_level"]))
    exposure = float(rng.uniform(*cfg["exposure_ms"]))
    noise = float(rng.uniform(*cfg["noise_std"]))
    gains = [round(level * float(g), 4) for g in cfg["casts"][cast]]
    return {"cast": cast, "light_level": round(level, 4), "exposure_ms": round(exposure, 2),
            "noise_std": round(noise, 4), "colour_gains": gains}


def variants(name: str, split: str) -> list[tuple[str, dict, dict]]:
    """(variant name, scene data, drawn light) of every seed of ``split`` in set ``name``."""
    if split not in SPLITS:
        raise ConfigError(f"scene set split must be one of {', '.join(SPLITS)}, got {split!r}")
    cfg = load_set(name)
    scenes = split_scenes(cfg, split)
    out = []
    for seed in cfg[split]["seeds"]:
        base = scenes[int(seed) % len(scenes)]
        light = draw(cfg, int(seed))
        data = load_yaml(base)
        camera = dict(data.get("camera") or {})
        camera.update({k: light[k] for k in ("colour_gains", "exposure_ms", "noise_std")})
        label = f"{base.stem}_{name}_s{seed}"
        data.update(name=label, camera=camera,
                    description=f"{data.get('description', base.stem)}; scene set {name} seed {seed}: "
                                f"{light['cast']} light at {light['light_level']:.2f}, exposure "
                                f"{light['exposure_ms']:.0f} ms, noise {light['noise_std']:.3f}")
        out.append((label, data, light))
    return out


def write(name: str, split: str, out_dir: Path) -> list[Path]:
    """Write the variants of ``split`` to ``out_dir`` (one YAML each); their paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for label, data, _ in variants(name, split):
        path = out_dir / f"{label}.yaml"
        path.write_text(f"# Generated by eyeinhand.sim.scene_sets from config/scenes/sets/{name}.yaml\n"
                        + yaml.safe_dump(data, sort_keys=False))
        paths.append(path)
    return paths


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 3:
        print("usage: python -m eyeinhand.sim.scene_sets NAME training|test OUT_DIR", file=sys.stderr)
        return 2
    try:
        paths = write(argv[0], argv[1], Path(argv[2]))
    except EyeInHandError as err:
        print(f"scene_sets: {err}", file=sys.stderr)
        return 2
    for path in paths:
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
