"""Reading a node's private parameters: ROS values merged over the defaults in config/<name>.yaml."""
from __future__ import annotations

from collections.abc import Sequence

import rospy

from eyeinhand import config


def read_private(config_name: str, spec: Sequence[config.Param], section: str | None = None) -> dict:
    """Return the checked values of ``spec``: ``~name`` if set, else the YAML default.

    ``section`` selects a sub-mapping of the YAML file. Raises ConfigError naming the parameter.
    """
    defaults = config.defaults(config_name)
    if section is not None:
        defaults = defaults.get(section, {})
    values = {p.name: rospy.get_param("~" + p.name, defaults.get(p.name)) for p in spec}
    return config.check(spec, values, where=rospy.get_name())
