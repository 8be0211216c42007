"""The harvest state machine: the states of :mod:`eyeinhand.harvest.states`,
:mod:`eyeinhand.harvest.look_and_move`, :mod:`eyeinhand.harvest.views` and :mod:`eyeinhand.harvest.plant_session`
by their labels, wired by the transition table."""
from __future__ import annotations

from pathlib import Path

from eyeinhand.config import CONFIG_DIR
from eyeinhand.fsm import StateMachine, build_state_machine, load_transitions
from eyeinhand.harvest import plant_session
from eyeinhand.harvest.look_and_move import LookAndMove
from eyeinhand.harvest.ports import HarvestPorts
from eyeinhand.harvest.states import ColdBoot, ErrorState, MoveToHome, Ready, RecoverView, ScanPlant, VisualServo
from eyeinhand.harvest.views import MoveToSee, PlanView

STATES = {"ColdBoot": ColdBoot, "Ready": Ready, "MoveToHome": MoveToHome, "ScanPlant": ScanPlant,
          "VisualServo": VisualServo, "RecoverView": RecoverView, "LookAndMove": LookAndMove,
          "PlanView": PlanView, "MoveToSee": MoveToSee, "Error": ErrorState,
          **plant_session.STATES}
"""The state classes by their labels in config/transitions*.yaml."""


def transitions_path(name: str) -> Path:
    path = Path(name)
    return path if path.is_absolute() else CONFIG_DIR / path


def build_machine(ports: HarvestPorts, cfg: dict, log=None) -> StateMachine:
    """Load the transition table named in ``cfg`` and build the machine (TransitionTableError if they do not fit)."""
    table = load_transitions(transitions_path(cfg["transitions_file"]))
    states = {label: cls(ports, cfg) for label, cls in STATES.items() if label in table.states}
    machine = build_state_machine(table, states, outcomes=("preempted",), log=log)
    machine.userdata.update(initial_userdata())
    return machine


def initial_userdata() -> dict:
    """The machine's userdata before its first cycle (and after a reset between trials: nothing carries over)."""
    return {"best_pose": None, "best_area_px": 0, "last_seen_pose": None, "last_seen_features": None,
            "recovery_attempts": 0, "error_cause": "", "servo_result": None, "resume_from_current": False,
            "view_search": None, "target_id": None, "target_position": None, "session_start_s": 0.0, "attempts": {},
            "tried": set(), "approach_line": None, "scan_harvests": 0, "rescan": False}
