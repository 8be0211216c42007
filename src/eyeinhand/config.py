"""Parameters and configuration files.

``config/*.yaml`` is the single source of every default. Code declares what it reads as a list of
:class:`Param` (type, unit in the doc, allowed range) and :func:`check` validates a mapping against
it, raising :class:`~eyeinhand.errors.ConfigError` with the parameter's name and allowed range.
Nodes merge ROS parameters over the YAML defaults (``eyeinhand.ros.params``); command-line tools
merge a user's YAML file over the same defaults.
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from eyeinhand.errors import ConfigError


def package_root(module: Path) -> Path:
    """The folder holding package.xml, config/, urdf/ and launch/, found from ``module`` (config.py).

    Source tree and catkin devel space (whose ``eyeinhand`` package runs the source files): the tree,
    two folders above ``src/eyeinhand/config.py``. Install space: ``<prefix>/share/eyeinhand``, the
    first one above the installed module (``<prefix>/lib/python3/dist-packages/eyeinhand/config.py``).
    No ROS and no environment variable needed. If neither matches, the source-tree guess stands and
    the first file read names the missing path.
    """
    here = module.resolve()
    tree = here.parents[2]
    if (tree / "package.xml").is_file() and (tree / "src" / "eyeinhand").is_dir():
        return tree
    for prefix in here.parents[1:]:
        share = prefix / "share" / "eyeinhand"
        if (share / "package.xml").is_file():
            return share
    return tree


PACKAGE_ROOT = package_root(Path(__file__))
CONFIG_DIR = PACKAGE_ROOT / "config"


@dataclass(frozen=True)
class Param:
    """One parameter: its name, Python type, a doc string with the unit, and allowed values."""

    name: str
    kind: type
    doc: str
    low: float | None = None
    high: float | None = None
    choices: tuple = ()

    def describe_range(self) -> str:
        if self.choices:
            return "one of " + ", ".join(map(str, self.choices))
        low = "-inf" if self.low is None else self.low
        high = "inf" if self.high is None else self.high
        return f"[{low}, {high}]"


def load_yaml(path: str | Path) -> dict[str, Any]:
    """Read a YAML mapping; a missing file, bad YAML or a non-mapping gives a one-line ConfigError."""
    path = Path(path)
    data = read_yaml(path)
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level, got {type(data).__name__}")
    return data


def read_yaml(path: str | Path) -> Any:
    """Read any YAML document; a missing file or bad YAML gives a one-line ConfigError."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as err:
        raise ConfigError(f"cannot read {path}: {err.strerror or err}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise ConfigError(f"{path}: invalid YAML{where}") from None
    return data


def defaults(name: str) -> dict[str, Any]:
    """The defaults in ``config/<name>.yaml``."""
    return load_yaml(CONFIG_DIR / f"{name}.yaml")


def _coerce(param: Param, value: Any, where: str) -> Any:
    kind = param.kind
    if kind is bool:
        if isinstance(value, bool):
            return value
    elif kind is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            value = float(value)
            if math.isfinite(value):
                return value
    elif kind is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
    elif kind is list:
        if isinstance(value, (list, tuple)):
            return list(value)
    elif kind is dict:
        if isinstance(value, dict):
            return value
    elif isinstance(value, kind):
        return value
    raise ConfigError(
        f"{where}: parameter '{param.name}' must be a finite {kind.__name__}, got {value!r} ({param.doc})"
    )


def check(spec: Sequence[Param], values: Mapping[str, Any], where: str = "config", allow_extra: bool = False) -> dict:
    """Validate ``values`` against ``spec`` and return a plain dict of the checked, coerced values.

    Every parameter of ``spec`` must be present. Unknown keys are an error unless ``allow_extra``.
    """
    known = {p.name for p in spec}
    extra = sorted(set(values) - known)
    if extra and not allow_extra:
        raise ConfigError(f"{where}: unknown parameter(s) {', '.join(extra)}; known: {', '.join(sorted(known))}")
    out: dict[str, Any] = {}
    for param in spec:
        if param.name not in values or values[param.name] is None:
            raise ConfigError(f"{where}: parameter '{param.name}' is missing ({param.doc})")
        value = _coerce(param, values[param.name], where)
        bad = (param.choices and value not in param.choices) or (
            isinstance(value, (int, float))
            and not isinstance(value, bool)
            and (
                (param.low is not None and value < param.low) or (param.high is not None and value > param.high)
            )
        )
        if bad:
            raise ConfigError(
                f"{where}: parameter '{param.name}' = {value!r} is outside {param.describe_range()} ({param.doc})"
            )
        out[param.name] = value
    return out
