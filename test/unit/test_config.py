"""Parameter checking: every error names the parameter and the allowed range."""
import pytest

from eyeinhand.config import Param, check, load_yaml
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
