"""``eyeinhand demo``: the main job. Until the harvest cycle lands it checks what exists and says so."""
from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    del parser  # no options yet


def run(args: argparse.Namespace) -> int:
    del args
    import baxter_core_msgs.msg  # noqa: F401  (checks the workspace build)
    import rospy  # noqa: F401

    import eyeinhand.msg  # noqa: F401

    print("eyeinhand demo: the environment is ready (rospy, eyeinhand and baxter_core_msgs import).")
    print("eyeinhand demo: the simulated harvest cycle is not implemented yet; nothing more to run.")
    return 0
