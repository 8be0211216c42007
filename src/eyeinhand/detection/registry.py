"""Detectors by name, chosen by configuration (the original loaded its Halcon procedures by name).

``config/fruit_detection.yaml`` holds ``detector`` (a name) and ``detectors`` (each detector's
parameters). A name is either registered here (:func:`register`) or a plug-in path
``"package.module:factory"``: the factory is called with the parameter mapping given under
``detectors.<that path>`` and must return an object with ``detect(rgb, want_masks=False)``.
So a launch file can switch detector and parameters without a code change.
"""
from __future__ import annotations

import copy
import importlib
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from eyeinhand import config
from eyeinhand.config import Param
from eyeinhand.detection.detectors import CielabBlobDetector, HsiRangeDetector, HsvRangeDetector
from eyeinhand.errors import ConfigError

CONFIG_NAME = "fruit_detection"

# name -> (factory(checked params) -> detector, parameter spec)
_REGISTRY: dict[str, tuple[Callable[[dict], Any], Sequence[Param]]] = {}


def register(name: str, factory: Callable[[dict], Any], spec: Sequence[Param]) -> None:
    """Make a detector available by ``name``; ``spec`` validates its parameters."""
    _REGISTRY[name] = (factory, tuple(spec))


def available() -> list[str]:
    """Registered detector names."""
    return sorted(_REGISTRY)


def create(name: str, params: Mapping[str, Any] | None = None) -> Any:
    """Build detector ``name`` from ``params`` merged over its defaults in config/fruit_detection.yaml."""
    defaults = config.defaults(CONFIG_NAME).get("detectors", {}) or {}
    merged = {**(defaults.get(name) or {}), **dict(params or {})}
    if name in _REGISTRY:
        factory, spec = _REGISTRY[name]
        return factory(config.check(spec, merged, where=f"detector {name}"))
    if ":" in name:
        module_name, _, attribute = name.partition(":")
        try:
            factory = getattr(importlib.import_module(module_name), attribute)
        except (ImportError, AttributeError) as err:
            raise ConfigError(f"detector plug-in {name!r} cannot be loaded: {err}") from None
        detector = factory(merged)
        if not callable(getattr(detector, "detect", None)):
            raise ConfigError(f"detector plug-in {name!r} returned an object without detect()")
        return detector
    raise ConfigError(f"unknown detector {name!r}; choose from {', '.join(available())} or 'module:factory'")


def merge_params(base: Mapping[str, Any], override: Mapping[str, Any]) -> dict:
    """The detection config ``override`` over ``base``: top-level keys replaced, ``detectors`` merged per name."""
    out = copy.deepcopy(dict(base))
    for key, value in override.items():
        if key == "detectors":
            if not isinstance(value, Mapping):
                raise ConfigError(f"'detectors' must map detector names to parameters, got {value!r}")
            detectors = out.setdefault("detectors", {}) or {}
            for name, params in value.items():
                if not isinstance(params, Mapping):
                    raise ConfigError(f"detectors.{name} must be a mapping of parameters, got {params!r}")
                detectors[name] = {**(detectors.get(name) or {}), **params}
            out["detectors"] = detectors
        else:
            out[key] = value
    return out


def load_config(path: str | Path | None = None) -> dict:
    """config/fruit_detection.yaml, with a user's file of the same shape merged over it."""
    data = config.defaults(CONFIG_NAME)
    if path is not None:
        data = merge_params(data, config.load_yaml(path))
    return data


def from_config(data: Mapping[str, Any]) -> Any:
    """Build the detector a detection config names (``detector`` + ``detectors.<name>``)."""
    name = data.get("detector")
    if not isinstance(name, str) or not name:
        raise ConfigError(f"'detector' must be a detector name; choose from {', '.join(available())}")
    return create(name, (data.get("detectors") or {}).get(name) or {})


register(CielabBlobDetector.name, CielabBlobDetector, CielabBlobDetector.SPEC)
register(HsvRangeDetector.name, HsvRangeDetector, HsvRangeDetector.SPEC)
register(HsiRangeDetector.name, HsiRangeDetector, HsiRangeDetector.SPEC)
