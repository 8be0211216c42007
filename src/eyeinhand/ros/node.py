"""The common frame of every eyeinhand node script: init, build, report bad configuration, spin."""
from __future__ import annotations

import sys
from collections.abc import Callable

import rospy

from eyeinhand.errors import EyeInHandError


def main(node_name: str, build: Callable[[], object]) -> None:
    """Initialise ``node_name``, build the node object and spin until shutdown.

    A configuration error while building is logged as one fatal line and the process exits with 2.
    If the node object has a ``shutdown()`` method it runs on shutdown (to leave the arm safe).
    """
    rospy.init_node(node_name)
    try:
        node = build()
    except EyeInHandError as err:
        rospy.logfatal("%s", err)
        sys.exit(2)
    shutdown = getattr(node, "shutdown", None)
    if callable(shutdown):
        rospy.on_shutdown(shutdown)
    rospy.spin()
