"""Our baxter_core_msgs must be wire-compatible with Rethink's: same md5sums as their definitions."""
from pathlib import Path

import baxter_core_msgs.msg
import baxter_core_msgs.srv
import pytest
from genmsg import MsgContext, compute_md5, msg_loader

ROOT = Path(__file__).resolve().parents[2]
OURS = ROOT / "interfaces" / "baxter_core_msgs"

# md5sums computed with genmsg from Rethink's baxter_core_msgs 1.2.0 definitions
# (baxter_common 6c4b0f3, the files in shared/reference/baxter/baxter_core_msgs). They are what a
# real Baxter's nodes announce; a field that differs in name, type, order or constant changes them.
RETHINK_MD5 = {
    "msg/EndpointState": "44bea01d596ff699fa1447bec34167ac",
    "msg/JointCommand": "19bfec8434dd568ab3c633d187c36f2e",
    "msg/AssemblyState": "356d9dd237ce73b2667da9235f541933",
    "srv/SolvePositionIK": "18cc92fd96853eb10b34de0b5c7d3cba",
}

SEARCH = {
    "baxter_core_msgs": [str(OURS / "msg")],
    "std_msgs": ["/usr/share/std_msgs/msg"],
    "geometry_msgs": ["/usr/share/geometry_msgs/msg"],
    "sensor_msgs": ["/usr/share/sensor_msgs/msg"],
}


def md5_of_our_file(kind_name: str) -> str:
    kind, name = kind_name.split("/")
    ctx = MsgContext.create_default()
    path = str(OURS / kind / f"{name}.{kind}")
    if kind == "msg":
        spec = msg_loader.load_msg_from_file(ctx, path, f"baxter_core_msgs/{name}")
        msg_loader.load_depends(ctx, spec, SEARCH)
    else:
        spec = msg_loader.load_srv_from_file(ctx, path, f"baxter_core_msgs/{name}")
        msg_loader.load_depends(ctx, spec.request, SEARCH)
        msg_loader.load_depends(ctx, spec.response, SEARCH)
    return compute_md5(ctx, spec)


@pytest.mark.parametrize("kind_name", sorted(RETHINK_MD5))
def test_definition_md5_matches_rethink(kind_name):
    assert md5_of_our_file(kind_name) == RETHINK_MD5[kind_name]


@pytest.mark.parametrize("kind_name", sorted(RETHINK_MD5))
def test_generated_python_class_carries_the_same_md5(kind_name):
    kind, name = kind_name.split("/")
    module = baxter_core_msgs.msg if kind == "msg" else baxter_core_msgs.srv
    assert getattr(module, name)._md5sum == RETHINK_MD5[kind_name]


def test_every_definition_is_built():
    for path in (OURS / "msg").glob("*.msg"):
        assert hasattr(baxter_core_msgs.msg, path.stem), path.name
    for path in (OURS / "srv").glob("*.srv"):
        assert hasattr(baxter_core_msgs.srv, path.stem), path.name
    assert len(list((OURS / "msg").glob("*.msg"))) == 25
    assert len(list((OURS / "srv").glob("*.srv"))) == 4
