"""A ROS-free, SMACH-like finite state machine engine (paper section 2.1.1).

* :class:`State`: a unit of behaviour with declared outcomes and input/output userdata keys.
* :class:`StateMachine`: a container of states that is itself a state, so machines nest; it
  carries userdata, remaps keys per child, supports preemption, forced transitions, introspection
  callbacks and a DOT export.
* :mod:`eyeinhand.fsm.transitions`: the transition table as data (YAML in the shape of the 2015
  ``transitions.yaml``), validated at load.
"""
from eyeinhand.fsm.core import (
    ERROR_OUTCOME,
    PREEMPTED_OUTCOME,
    CallbackState,
    FSMError,
    State,
    StateMachine,
    UserData,
)
from eyeinhand.fsm.transitions import StateSpec, TransitionTable, build_state_machine, load_transitions

__all__ = [
    "ERROR_OUTCOME",
    "PREEMPTED_OUTCOME",
    "CallbackState",
    "FSMError",
    "State",
    "StateMachine",
    "StateSpec",
    "TransitionTable",
    "UserData",
    "build_state_machine",
    "load_transitions",
]
