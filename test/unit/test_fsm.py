"""The SMACH-like engine: outcomes, userdata and remapping, nesting, errors, preemption, YAML tables."""
from __future__ import annotations

import threading

import pytest

from eyeinhand.fsm import (
    ERROR_OUTCOME,
    CallbackState,
    FSMError,
    State,
    StateMachine,
    build_state_machine,
    load_transitions,
)
from eyeinhand.fsm.transitions import TransitionTableError


class Counter(State):
    """Adds one to ``count``; 'again' until it reaches ``limit``, then 'done'."""

    def __init__(self, limit):
        super().__init__(["again", "done"], input_keys=["count"], output_keys=["count"])
        self.limit = limit

    def execute(self, ud):
        ud.count = ud.count + 1
        return "done" if ud.count >= self.limit else "again"


class Blocking(State):
    """Waits for preemption (bounded) and reports whether it came."""

    def __init__(self):
        super().__init__(["finished", "preempted"])
        self.started = threading.Event()

    def execute(self, ud):
        self.started.set()
        return "preempted" if self.wait_preempt(5.0) else "finished"


def test_loop_until_done_and_userdata_written():
    sm = StateMachine(["end"])
    sm.userdata["count"] = 0
    sm.add("COUNT", Counter(3), {"again": "COUNT", "done": "end"})
    assert sm.execute() == "end"
    assert sm.userdata["count"] == 3


def test_nested_machine_with_remapping():
    inner = StateMachine(["inner_done"], input_keys=["n"], output_keys=["n"])
    inner.add("INC", Counter(2), {"again": "INC", "done": "inner_done"}, remapping={"count": "n"})
    outer = StateMachine(["finished"])
    outer.userdata["total"] = 0
    outer.add("SUB", inner, {"inner_done": "finished"}, remapping={"n": "total"})
    assert outer.execute() == "finished"
    assert outer.userdata["total"] == 2


def test_reading_undeclared_key_takes_error_path():
    bad = CallbackState(lambda ud: ud["secret"] and "ok", ["ok"])
    sm = StateMachine(["ok", "failed"])
    sm.userdata["secret"] = 1
    sm.add("BAD", bad, {"ok": "ok", "error": "failed"})
    assert sm.execute() == "failed"
    assert "not among its input keys" in sm.userdata["error_cause"]
    assert sm.last_error.state == "BAD"


def test_exception_takes_error_transition_and_records_cause():
    def boom(ud):
        raise RuntimeError("camera unplugged")

    seen = []
    sm = StateMachine(["ok", "recovered"])
    sm.add("BOOM", CallbackState(boom, ["ok"]), {"ok": "ok", "error": "RECOVER"})
    sm.add("RECOVER", CallbackState(lambda ud: seen.append(ud["cause"]) or "ok", ["ok"], input_keys=["cause"]),
           {"ok": "recovered"}, remapping={"cause": "error_cause"})
    assert sm.execute() == "recovered"
    assert seen == ["BOOM: RuntimeError: camera unplugged"]


def test_exception_without_error_transition_ends_container_with_error():
    sm = StateMachine(["ok", ERROR_OUTCOME])
    sm.add("BOOM", CallbackState(lambda ud: 1 / 0, ["ok"]), {"ok": "ok"})
    assert sm.execute() == ERROR_OUTCOME


def test_exception_with_no_error_path_raises_not_hangs():
    sm = StateMachine(["ok"])
    sm.add("BOOM", CallbackState(lambda ud: 1 / 0, ["ok"]), {"ok": "ok"})
    with pytest.raises(FSMError, match="BOOM"):
        sm.execute()


def test_undeclared_outcome_is_an_error():
    sm = StateMachine(["ok", ERROR_OUTCOME])
    sm.add("ODD", CallbackState(lambda ud: "surprise", ["ok"]), {"ok": "ok"})
    assert sm.execute() == ERROR_OUTCOME
    assert "surprise" in sm.last_error.message


def _run_in_thread(sm):
    result = {}
    thread = threading.Thread(target=lambda: result.setdefault("outcome", sm.execute()), daemon=True)
    thread.start()
    return thread, result


def test_preemption_reaches_the_running_nested_state():
    blocking = Blocking()
    inner = StateMachine(["inner_finished", "preempted"])
    inner.add("WAIT", blocking, {"finished": "inner_finished", "preempted": "preempted"})
    outer = StateMachine(["finished", "preempted"])
    outer.add("INNER", inner, {"inner_finished": "finished", "preempted": "preempted"})
    thread, result = _run_in_thread(outer)
    assert blocking.started.wait(5.0)
    assert outer.active_path() == ["INNER", "WAIT"]
    outer.request_preempt()
    thread.join(5.0)
    assert not thread.is_alive()
    assert result["outcome"] == "preempted"


def test_request_transition_forces_the_next_state():
    blocking = Blocking()
    sm = StateMachine(["end"])
    sm.add("WAIT", blocking, {"finished": "FORCED", "preempted": "OTHER"})
    sm.add("OTHER", CallbackState(lambda ud: "done", ["done"]), {"done": "end"})
    sm.add("FORCED", CallbackState(lambda ud: (ud.__setitem__("hit", True), "done")[1], ["done"],
                                   output_keys=["hit"]), {"done": "end"})
    transitions = []
    sm.register_transition_cb(lambda a, o, b: transitions.append((a, o, b)))
    thread, result = _run_in_thread(sm)
    assert blocking.started.wait(5.0)
    sm.request_transition("FORCED")
    thread.join(5.0)
    assert result["outcome"] == "end"
    assert sm.userdata["hit"] is True
    assert transitions == [("WAIT", "forced", "FORCED"), ("FORCED", "done", "end")]
    with pytest.raises(FSMError, match="unknown state 'NOPE'"):
        sm.request_transition("NOPE")


def test_callbacks_in_order_and_a_failing_callback_does_not_break_the_run():
    log = []
    messages = []
    sm = StateMachine(["end"], log=messages.append)
    sm.userdata["count"] = 0
    sm.add("A", Counter(2), {"again": "A", "done": "B"})
    sm.add("B", CallbackState(lambda ud: "x", ["x"]), {"x": "end"})
    sm.register_start_cb(lambda label, ud: log.append(("start", label)))
    sm.register_transition_cb(lambda a, o, b: log.append(("go", a, o, b)))
    sm.register_termination_cb(lambda outcome: log.append(("end", outcome)))
    sm.register_start_cb(lambda label, ud: 1 / 0)
    assert sm.execute() == "end"
    assert log == [("start", "A"), ("go", "A", "again", "A"), ("start", "A"), ("go", "A", "done", "B"),
                   ("start", "B"), ("go", "B", "x", "end"), ("end", "end")]
    assert messages and "ZeroDivisionError" not in messages[0] and "failed" in messages[0]


def test_dot_export_lists_states_outcomes_and_edges():
    inner = StateMachine(["ok"])
    inner.add("X", CallbackState(lambda ud: "ok", ["ok"]), {"ok": "ok"})
    sm = StateMachine(["end"])
    sm.add("A", CallbackState(lambda ud: "go", ["go"]), {"go": "SUB"})
    sm.add("SUB", inner, {"ok": "end"})
    dot = sm.to_dot("test")
    assert dot.startswith('digraph "test" {')
    assert '"A" -> "SUB" [label="go"];' in dot
    assert '"SUB" -> "end" [label="ok"];' in dot
    assert 'subgraph "cluster_SUB"' in dot and '"SUB/X" -> "SUB/ok" [label="ok"];' in dot


def test_check_names_unknown_target_unknown_outcome_missing_outcome():
    sm = StateMachine(["end"])
    sm.add("A", CallbackState(lambda ud: "go", ["go", "stay"]), {"go": "NOWHERE", "jump": "end"})
    with pytest.raises(FSMError) as err:
        sm.check()
    text = str(err.value)
    assert "unknown state 'NOWHERE'" in text
    assert "unknown outcome 'jump'" in text
    assert "no transition for its outcome 'stay'" in text


# --- YAML tables -------------------------------------------------------------------------------
TABLE = [
    {"start_state": "Idle"},
    {"outcomes": ["quit"]},
    {"state": {"state_label": "Idle", "descriptive_name": "waiting", "transitions": {"go": "Work", "stop": "quit"}}},
    {"state": {"label": "Work", "description": "working", "transitions": {"done": "Idle", "error": "Idle"}}},
]


def _states():
    return {"Idle": CallbackState(lambda ud: "stop", ["go", "stop"]),
            "Work": CallbackState(lambda ud: "done", ["done"])}


def test_table_loads_both_key_spellings_and_builds():
    table = load_transitions(TABLE)
    assert table.start_state == "Idle"
    assert table.states["Work"].description == "working"
    sm = build_state_machine(table, _states())
    assert sm.execute() == "quit"
    assert sm.description_of("Idle") == "waiting"


def test_table_yaml_file_round_trip(tmp_path):
    import yaml
    path = tmp_path / "t.yaml"
    path.write_text(yaml.safe_dump(TABLE))
    assert load_transitions(path).states.keys() == {"Idle", "Work"}
    path.write_text("- start_state: [unclosed")
    with pytest.raises(TransitionTableError, match="invalid YAML at line 1"):
        load_transitions(path)


@pytest.mark.parametrize("mutate, message", [
    (lambda t: t[2]["state"]["transitions"].update(go="Wrok"), "unknown state 'Wrok'"),
    (lambda t: t.append({"state": {"label": "Orphan", "transitions": {"x": "Idle"}}}), "unreachable state(s) from "
                                                                                         "'Idle': Orphan"),
    (lambda t: t.__setitem__(0, {"start_state": "Nope"}), "start_state 'Nope' is not a defined state"),
    (lambda t: t.append({"state": {"label": "Idle", "transitions": {"x": "Idle"}}}), "'Idle' is defined twice"),
    (lambda t: t.append({"bogus": 1}), "unknown key 'bogus'"),
    (lambda t: t[3]["state"].pop("transitions"), "'Work' has no transitions"),
])
def test_table_errors_name_the_problem(mutate, message):
    import copy
    table = copy.deepcopy(TABLE)
    mutate(table)
    with pytest.raises(TransitionTableError) as err:
        load_transitions(table)
    assert message in str(err.value)


def test_build_names_unknown_and_missing_outcomes_and_missing_implementations():
    table = load_transitions(TABLE)
    states = _states()
    states["Idle"] = CallbackState(lambda ud: "go", ["go", "stop", "pause"])
    states["Work"] = CallbackState(lambda ud: "done", ["finished"])
    with pytest.raises(TransitionTableError) as err:
        build_state_machine(table, states)
    text = str(err.value)
    assert "state 'Idle': missing transition(s) for outcome(s) 'pause'" in text
    assert "state 'Work': unknown outcome(s) 'done'" in text
    del states["Work"]
    with pytest.raises(TransitionTableError, match="no implementation for state"):
        build_state_machine(table, states)


def test_project_transitions_yaml_is_valid():
    from eyeinhand.config import CONFIG_DIR
    table = load_transitions(CONFIG_DIR / "transitions.yaml")
    assert {"ColdBoot", "Ready", "MoveToHome", "ScanPlant", "VisualServo", "Error"} <= set(table.states)
    assert table.start_state == "ColdBoot"
    assert all(spec.description for spec in table.states.values())
