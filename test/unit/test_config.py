"""Parameter checking: every error names the parameter and the allowed range."""
from pathlib import Path

import pytest

from eyeinhand import config as config_module
from eyeinhand.config import CONFIG_DIR, PACKAGE_ROOT, Param, check, load_yaml, package_root
from eyeinhand.errors import ConfigError

SPEC = [
    Param("gain", float, "servo gain lambda", low=0.0, high=1.0),
    Param("rate_hz", int, "loop rate, Hz", low=1),
    Param("backend", str, "IBVS backend", choices=("visp", "numpy")),
    Param("enabled", bool, "switch"),
]
GOOD = {"gain": 0.3, "rate_hz": 20, "backend": "visp", "enabled": True}


def test_good_values_pass_and_ints_become_floats():
    out = check(SPEC, {**GOOD, "gain": 1})
    assert out["gain"] == 1.0 and isinstance(out["gain"], float)


@pytest.mark.parametrize("key, value, words", [
    ("gain", 1.5, ["gain", "[0.0, 1.0]"]),
    ("gain", float("nan"), ["gain", "finite"]),
    ("rate_hz", 0, ["rate_hz", "[1, inf]"]),
    ("rate_hz", 2.5, ["rate_hz", "int"]),
    ("backend", "cuda", ["backend", "visp, numpy"]),
    ("enabled", "yes", ["enabled", "bool"]),
])
def test_bad_values_name_the_parameter(key, value, words):
    with pytest.raises(ConfigError) as info:
        check(SPEC, {**GOOD, key: value}, where="/node")
    message = str(info.value)
    assert message.startswith("/node:")
    for word in words:
        assert word in message


def test_missing_and_unknown_parameters():
    with pytest.raises(ConfigError, match="'rate_hz' is missing"):
        check(SPEC, {k: v for k, v in GOOD.items() if k != "rate_hz"})
    with pytest.raises(ConfigError, match="unknown parameter.*speed"):
        check(SPEC, {**GOOD, "speed": 1})
    assert "speed" not in check(SPEC, {**GOOD, "speed": 1}, allow_extra=True)


def test_load_yaml_errors_are_one_line(tmp_path):
    with pytest.raises(ConfigError, match="cannot read"):
        load_yaml(tmp_path / "absent.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("a: [1, 2\n")
    with pytest.raises(ConfigError, match="invalid YAML at line"):
        load_yaml(bad)
    (tmp_path / "list.yaml").write_text("- 1\n")
    with pytest.raises(ConfigError, match="expected a mapping"):
        load_yaml(tmp_path / "list.yaml")


def _layout(root, files):
    for name in files:
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text("")


def test_package_root_is_the_source_tree_here():
    assert (PACKAGE_ROOT / "package.xml").is_file() and (CONFIG_DIR / "application_control.yaml").is_file()
    assert package_root(Path(config_module.__file__)) == PACKAGE_ROOT


def test_package_root_of_an_install_space_is_its_share_folder(tmp_path):
    module = "install/lib/python3/dist-packages/eyeinhand/config.py"
    _layout(tmp_path, [module, "install/share/eyeinhand/package.xml"])
    assert package_root(tmp_path / module) == (tmp_path / "install/share/eyeinhand").resolve()


def test_package_root_prefers_the_source_layout(tmp_path):
    # a source tree that also holds an install space (catkin_make's build/install): each finds its own
    _layout(tmp_path, ["package.xml", "src/eyeinhand/config.py",
                       "build/install/lib/python3/dist-packages/eyeinhand/config.py",
                       "build/install/share/eyeinhand/package.xml"])
    assert package_root(tmp_path / "src/eyeinhand/config.py") == tmp_path.resolve()
    installed = tmp_path / "build/install/lib/python3/dist-packages/eyeinhand/config.py"
    assert package_root(installed) == (tmp_path / "build/install/share/eyeinhand").resolve()


def test_package_root_without_either_layout_is_the_source_guess(tmp_path):
    _layout(tmp_path, ["a/b/eyeinhand/config.py"])
    assert package_root(tmp_path / "a/b/eyeinhand/config.py") == (tmp_path / "a").resolve()
