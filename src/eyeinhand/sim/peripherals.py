"""Baxter's parts besides the right arm, as the simulator presents them (pure Python, no pybullet, no ROS).

The SDK's constructors (baxter_interface RobotEnable, Gripper, Head, Navigator, DigitalIO) wait for
these states at start-up; the values follow the baxter_core_msgs comments:

* :class:`EStop`: the e-stop fields of AssemblyState. A software stop (``/robot/set_super_stop``)
  asserts the stop with ``estop_button`` ESTOP_BUTTON_UNKNOWN (2, "asserted by a non-user source") and
  ``estop_source`` ESTOP_SOURCE_UNKNOWN (2); a reset clears both to 0. ``ready`` is true only while the
  robot is enabled, not stopped and without error.
* :class:`StandInGripper`: the right gripper. There is no gripper physics in this simulator: the
  state's ``position`` (%, 0 closed, 100 open) follows the commands at once, ``moving`` is 0,
  ``gripping`` and ``missed`` are 2 (unknown: nothing senses an object), and the state's and
  properties' JSON fields say it is a stand-in.
* :class:`DigitalIO`: Baxter's digital inputs (buttons and cuffs, never pressed here) and outputs
  (the navigator lights, which do follow ``/robot/digital_io/command``), and the four navigators'
  states built from them.
"""
from __future__ import annotations

import json
import math

from eyeinhand.sim.commands import Notice, Rejected

# AssemblyState constants (baxter_core_msgs/AssemblyState.msg)
ESTOP_BUTTON_UNPRESSED, ESTOP_BUTTON_UNKNOWN = 0, 2
ESTOP_SOURCE_NONE, ESTOP_SOURCE_UNKNOWN = 0, 2
# EndEffectorState tristates
STATE_FALSE, STATE_TRUE, STATE_UNKNOWN = 0, 1, 2

NAVIGATORS = ("left", "right", "torso_left", "torso_right")
NAVIGATOR_BUTTONS = ("ok", "back", "show")   # buttons[0] wheel press, [1] above, [2] below the wheel
NAVIGATOR_LIGHTS = ("inner", "outer")
_ARM_INPUTS = ("lower_button", "upper_button", "lower_cuff", "shoulder_button")


def _io_names() -> tuple[tuple[str, ...], tuple[str, ...]]:
    inputs = [f"{nav}_button_{b}" for nav in NAVIGATORS for b in NAVIGATOR_BUTTONS]
    inputs += [f"{side}_{name}" for side in ("left", "right") for name in _ARM_INPUTS]
    outputs = [f"{nav}_{light}_light" for nav in NAVIGATORS for light in NAVIGATOR_LIGHTS]
    return tuple(sorted(inputs)), tuple(sorted(outputs))


DIGITAL_INPUTS, DIGITAL_OUTPUTS = _io_names()


class EStop:
    """The stop and e-stop fields of /robot/state (the enabled flag lives with the arm)."""

    def __init__(self):
        self.stopped = False
        self.button = ESTOP_BUTTON_UNPRESSED
        self.source = ESTOP_SOURCE_NONE

    def stop(self) -> None:
        """Software stop: asserted by a non-user source, so button and source are 'unknown'."""
        self.stopped, self.button, self.source = True, ESTOP_BUTTON_UNKNOWN, ESTOP_SOURCE_UNKNOWN

    def reset(self) -> None:
        self.stopped, self.button, self.source = False, ESTOP_BUTTON_UNPRESSED, ESTOP_SOURCE_NONE

    def fields(self, enabled: bool, error: bool = False) -> dict:
        """AssemblyState's fields by name."""
        return {"ready": bool(enabled and not self.stopped and not error), "enabled": bool(enabled),
                "stopped": self.stopped, "error": bool(error), "estop_button": self.button,
                "estop_source": self.source}


class StandInGripper:
    """The right gripper without physics: commands set the reported state, nothing is grasped."""

    NOTE = "stand-in: no gripper physics; position follows commands at once, nothing senses an object"
    COMMANDS = ("no_op", "set", "configure", "reboot", "reset", "calibrate", "clear_calibration",
                "prepare_to_grip", "grip", "release", "go", "stop")
    ID = 1

    def __init__(self):
        self.position = 100.0        # %, 0 closed .. 100 open
        self.command = ""
        self.sender = ""
        self.sequence = 0

    def properties(self) -> dict:
        """EndEffectorProperties' fields: ui_type PASSIVE_GRIPPER (3), which the SDK calls 'custom'."""
        return {"id": self.ID, "ui_type": 3, "manufacturer": "eyeinhand", "product": "simulated stand-in gripper",
                "controls_grip": True, "controls_position": True,
                "properties": json.dumps({"stand_in": True, "note": self.NOTE})}

    def state(self) -> dict:
        """EndEffectorState's fields (tristates 0 false, 1 true, 2 unknown)."""
        return {"id": self.ID, "enabled": STATE_TRUE, "calibrated": STATE_TRUE, "ready": STATE_TRUE,
                "moving": STATE_FALSE, "gripping": STATE_UNKNOWN, "missed": STATE_UNKNOWN, "error": STATE_FALSE,
                "reverse": STATE_FALSE, "position": self.position, "force": 0.0,
                "state": json.dumps({"stand_in": True, "note": self.NOTE}), "command": self.command,
                "command_sender": self.sender, "command_sequence": self.sequence}

    def handle(self, command: str, args: str, sender: str = "", sequence: int = 0) -> list[Notice]:
        """Apply one EndEffectorCommand: grip closes (0 %), release opens (100 %), go moves to
        ``{"position": p}`` (clipped to [0, 100]); the other well-known commands change nothing.

        Raises :class:`Rejected` for an unknown command or unusable arguments (the state is unchanged)."""
        if command not in self.COMMANDS:
            raise Rejected("gripper command",
                           f"unknown gripper command {command!r} (known: {', '.join(self.COMMANDS)})")
        notices = []
        if command == "go":
            try:
                target = float(json.loads(args or "{}")["position"])
            except (ValueError, KeyError, TypeError) as err:
                raise Rejected("gripper args", f"gripper 'go' needs args {{\"position\": 0..100}}, got {args!r} "
                                               f"({type(err).__name__})") from None
            if not math.isfinite(target):
                raise Rejected("gripper args", f"gripper 'go' position {target} is not finite")
            clipped = min(max(target, 0.0), 100.0)
            if clipped != target:
                notices.append(Notice("gripper position clipped", f"gripper position {target} clipped to {clipped}"))
            self.position = clipped
        elif command == "grip":
            self.position = 0.0
        elif command == "release":
            self.position = 100.0
        self.command, self.sender, self.sequence = command, sender, int(sequence)
        return notices


class DigitalIO:
    """Digital inputs (never pressed) and outputs (set by commands), and the navigators built on them."""

    def __init__(self):
        self.values = dict.fromkeys(DIGITAL_INPUTS + DIGITAL_OUTPUTS, False)

    def states(self) -> list[tuple[str, bool, bool]]:
        """(name, state, isInputOnly) of every digital IO."""
        return [(name, self.values[name], name in DIGITAL_INPUTS) for name in sorted(self.values)]

    def set_output(self, name: str, value: bool) -> None:
        """DigitalOutputCommand: an unknown name or an input raises :class:`Rejected`."""
        if name not in DIGITAL_OUTPUTS:
            kind = "an input" if name in DIGITAL_INPUTS else "not a digital IO"
            raise Rejected("digital output", f"digital output {name!r} ignored: {kind} (outputs: "
                                             f"{', '.join(DIGITAL_OUTPUTS)})")
        self.values[name] = bool(value)

    def navigator(self, location: str) -> dict:
        """NavigatorState's fields of ``location``: buttons from the inputs, lights from the outputs."""
        return {"button_names": list(NAVIGATOR_BUTTONS),
                "buttons": [self.values[f"{location}_button_{b}"] for b in NAVIGATOR_BUTTONS], "wheel": 0,
                "light_names": list(NAVIGATOR_LIGHTS),
                "lights": [self.values[f"{location}_{light}_light"] for light in NAVIGATOR_LIGHTS]}
