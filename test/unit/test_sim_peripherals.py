"""The simulator's non-arm parts as baxter_core_msgs' comments define them (eyeinhand.sim.peripherals)."""
import json

import pytest

from eyeinhand.sim.commands import Rejected
from eyeinhand.sim.peripherals import DIGITAL_INPUTS, DIGITAL_OUTPUTS, NAVIGATORS, DigitalIO, EStop, StandInGripper


def test_ready_only_while_enabled_and_a_software_stop_reports_an_unknown_button_and_source():
    e = EStop()
    assert e.fields(enabled=False)["ready"] is False
    assert e.fields(enabled=True) == {"ready": True, "enabled": True, "stopped": False, "error": False,
                                      "estop_button": 0, "estop_source": 0}
    e.stop()
    assert e.fields(enabled=True)["ready"] is False
    assert (e.stopped, e.button, e.source) == (True, 2, 2)   # ESTOP_BUTTON_UNKNOWN, ESTOP_SOURCE_UNKNOWN
    e.reset()
    assert e.fields(enabled=False) == {"ready": False, "enabled": False, "stopped": False, "error": False,
                                       "estop_button": 0, "estop_source": 0}
    assert e.fields(enabled=True, error=True)["ready"] is False


def test_gripper_position_follows_commands_and_says_it_is_a_stand_in():
    g = StandInGripper()
    assert g.state()["position"] == 100.0
    g.handle("grip", "", "me", 3)
    state = g.state()
    assert (state["position"], state["command"], state["command_sender"], state["command_sequence"]) == \
        (0.0, "grip", "me", 3)
    assert state["gripping"] == 2 and state["moving"] == 0          # unknown: nothing senses an object
    assert json.loads(state["state"])["stand_in"] is True
    notices = g.handle("go", json.dumps({"position": 140}))
    assert g.position == 100.0 and notices[0].cause == "gripper position clipped"
    g.handle("go", '{"position": 42.5}')
    assert g.position == 42.5
    g.handle("release", "")
    assert g.position == 100.0
    props = g.properties()
    assert props["ui_type"] == 3 and json.loads(props["properties"])["stand_in"] is True


@pytest.mark.parametrize("command, args", [("squeeze", ""), ("go", "not json"), ("go", "{}"),
                                           ("go", '{"position": "NaN"}')])
def test_bad_gripper_commands_change_nothing(command, args):
    g = StandInGripper()
    g.handle("go", '{"position": 30}', "a", 1)
    with pytest.raises(Rejected):
        g.handle(command, args, "b", 2)
    assert (g.position, g.command, g.sender, g.sequence) == (30.0, "go", "a", 1)


def test_navigator_lights_follow_the_outputs_and_inputs_cannot_be_set():
    io = DigitalIO()
    assert {"left_lower_cuff", "right_button_ok"} <= set(DIGITAL_INPUTS)
    assert all(f"{loc}_{light}_light" in DIGITAL_OUTPUTS for loc in NAVIGATORS for light in ("inner", "outer"))
    io.set_output("torso_left_outer_light", True)
    nav = io.navigator("torso_left")
    assert nav["light_names"] == ["inner", "outer"] and nav["lights"] == [False, True]
    assert nav["buttons"] == [False, False, False] and nav["wheel"] == 0
    for name in ("left_lower_cuff", "no_such_io"):
        with pytest.raises(Rejected):
            io.set_output(name, True)
    states = {name: (value, input_only) for name, value, input_only in io.states()}
    assert states["torso_left_outer_light"] == (True, False) and states["left_lower_cuff"] == (False, True)
