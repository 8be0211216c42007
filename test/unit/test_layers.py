"""The layer rule, by test: no module of the core (src/eyeinhand outside ros/) imports ROS.

In a fresh interpreter, a ``sys.meta_path`` finder makes rospy, rosgraph, roslaunch, rosbag, actionlib,
tf2_ros, the message packages and eyeinhand's generated msg/srv modules (and eyeinhand.ros, which
imports them) unimportable; then every core module is imported. A module that imports one of them at
import time fails the test, named with the import it tried. Imports inside functions are checked
from the source: only a subcommand's ``run`` may import eyeinhand.ros (where the CLI dispatches it).
"""
from __future__ import annotations

import ast
import json
import subprocess
import sys
import textwrap
from pathlib import Path

from eyeinhand.config import PACKAGE_ROOT

PACKAGE_DIR = PACKAGE_ROOT / "src" / "eyeinhand"
ROS_TOP_LEVEL = ("rospy", "rosgraph", "roslaunch", "rosbag", "rosnode", "rostopic", "rosservice", "rosparam",
                 "rostest", "rosunit", "roslib", "rospkg", "genpy", "genmsg", "actionlib", "tf", "tf2_ros", "tf2_py",
                 "tf_conversions", "message_filters", "cv_bridge", "topic_tools", "dynamic_reconfigure")
ROS_SUFFIXES = ("_msgs", "_srvs")
ROS_EYEINHAND = ("eyeinhand.msg", "eyeinhand.srv", "eyeinhand.action", "eyeinhand.ros")

CHILD = textwrap.dedent("""
    import importlib, json, pkgutil, sys, traceback

    TOP, SUFFIXES, OURS = json.loads(sys.argv[1])

    def ros(name):
        top = name.split(".")[0]
        return top in TOP or top.endswith(tuple(SUFFIXES)) or any(name == o or name.startswith(o + ".") for o in OURS)

    class NoRos:
        def find_spec(self, name, path=None, target=None):
            if ros(name):
                raise ImportError(f"the ROS module {name!r} is not importable here", name=name)
            return None

    sys.meta_path.insert(0, NoRos())
    import eyeinhand
    failures = []
    for info in pkgutil.walk_packages(eyeinhand.__path__, "eyeinhand."):
        if ros(info.name):
            continue
        try:
            importlib.import_module(info.name)
        except Exception as err:
            frames = [f for f in traceback.extract_tb(err.__traceback__) if "/eyeinhand/" in f.filename]
            where = f"{frames[-1].filename}:{frames[-1].lineno}" if frames else "?"
            what = f"imports {err.name}" if isinstance(err, ImportError) else f"{type(err).__name__}: {err}"
            failures.append(f"{info.name}: {what} ({where})")
    print(json.dumps({"failures": failures, "loaded": sorted(m for m in sys.modules if m.startswith("eyeinhand"))}))
""")


def core_modules() -> list[Path]:
    return sorted(p for p in PACKAGE_DIR.rglob("*.py") if "ros" not in p.relative_to(PACKAGE_DIR).parts[:-1])


def import_core(extra_path: str | None = None) -> dict:
    """Import every core module in a child whose ROS packages are blocked; {"failures": [...], "loaded": [...]}."""
    env_path = [extra_path] if extra_path else []
    code = "import sys; sys.path[:0] = " + json.dumps(env_path) + "\n" + CHILD
    proc = subprocess.run([sys.executable, "-c", code, json.dumps([ROS_TOP_LEVEL, ROS_SUFFIXES, ROS_EYEINHAND])],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def is_ros(name: str) -> bool:
    top = name.split(".")[0]
    return top in ROS_TOP_LEVEL or top.endswith(ROS_SUFFIXES) or name.startswith(ROS_EYEINHAND)


def imports_in(path: Path) -> list[tuple[str, int, str]]:
    """(imported module, line, enclosing function or '') of every import statement in ``path``."""
    tree = ast.parse(path.read_text(), str(path))
    found = []

    def visit(node, function):
        for child in ast.iter_child_nodes(node):
            inner = child.name if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)) else function
            if isinstance(child, ast.Import):
                found.extend((alias.name, child.lineno, function) for alias in child.names)
            elif isinstance(child, ast.ImportFrom) and child.level == 0 and child.module:
                found.append((child.module, child.lineno, function))
                found.extend((f"{child.module}.{a.name}", child.lineno, function) for a in child.names)
            visit(child, inner)

    visit(tree, "")
    return found


def test_the_core_imports_without_ros():
    result = import_core()
    assert result["failures"] == [], "\n".join(result["failures"])
    # the walk really imported the core: every module outside ros/ was loaded, none of ros/
    expected = {".".join(("eyeinhand", *p.relative_to(PACKAGE_DIR).with_suffix("").parts)).removesuffix(".__init__")
                for p in core_modules()}
    assert expected <= set(result["loaded"]), sorted(expected - set(result["loaded"]))
    assert not any(m == "eyeinhand.ros" or m.startswith("eyeinhand.ros.") for m in result["loaded"])


def test_no_core_function_imports_ros():
    """Imports inside functions are not run by the import test: ROS only in a subcommand's run, via eyeinhand.ros."""
    bad = []
    for path in core_modules():
        for name, line, function in imports_in(path):
            allowed = function == "run" and name.startswith("eyeinhand.ros.")
            if is_ros(name) and not allowed:
                bad.append(f"{path.relative_to(PACKAGE_DIR.parent)}:{line}: imports {name}")
    assert bad == [], "\n".join(bad)


def test_the_check_fails_on_a_core_module_that_imports_rospy(tmp_path):
    """A copy of the package with ``import rospy`` added to one core module is caught, named with the import."""
    import shutil

    copy = tmp_path / "src" / "eyeinhand"
    shutil.copytree(PACKAGE_DIR, copy, ignore=shutil.ignore_patterns("__pycache__"))
    (tmp_path / "config").symlink_to(PACKAGE_ROOT / "config")
    target = copy / "arm" / "trajectory.py"
    target.write_text(target.read_text() + "\nimport rospy  # noqa: E402\n")
    result = import_core(str(tmp_path / "src"))
    assert any(f.startswith("eyeinhand.arm.trajectory: imports rospy") for f in result["failures"]), result["failures"]
