"""The transition table as data: YAML in the shape of the 2015 ``transitions.yaml``.

The file is a YAML list::

    - start_state: ColdBoot
    - outcomes: [shutdown]          # optional: the machine's own terminal outcomes
    - state:
        state_label: ColdBoot       # or ``label``
        descriptive_name: Waits...  # or ``description``
        transitions:
          ready: Ready              # outcome -> next state (or a terminal outcome)
          not ready: Error

:func:`load_transitions` validates the table on its own (unknown target states, states unreachable
from the start state, duplicate labels, malformed entries); :func:`build_state_machine` validates it
against the state implementations (outcomes in the table a state does not declare, declared outcomes
without a transition, states without an implementation). Each error names what is wrong.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from eyeinhand.config import read_yaml
from eyeinhand.errors import ConfigError
from eyeinhand.fsm.core import ERROR_OUTCOME, State, StateMachine


class TransitionTableError(ConfigError):
    """The transition table is malformed or does not fit the states."""


@dataclass(frozen=True)
class StateSpec:
    """One state of the table: label, description and outcome -> next state."""

    label: str
    description: str
    transitions: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class TransitionTable:
    """A validated table: start state, states in file order, terminal outcomes of the machine."""

    start_state: str
    states: dict[str, StateSpec]
    outcomes: tuple[str, ...] = ()
    source: str = "transitions"

    def targets(self) -> set[str]:
        return {t for spec in self.states.values() for t in spec.transitions.values()}


def _parse(data: Any, where: str) -> TransitionTable:
    if not isinstance(data, list):
        raise TransitionTableError(f"{where}: expected a YAML list of '- start_state:' and '- state:' entries, "
                                   f"got {type(data).__name__}")
    start = None
    outcomes: tuple[str, ...] = ()
    states: dict[str, StateSpec] = {}
    for index, entry in enumerate(data):
        item = f"{where}: entry {index + 1}"
        if not isinstance(entry, dict) or len(entry) != 1:
            raise TransitionTableError(f"{item}: expected one of 'start_state', 'outcomes', 'state', got {entry!r}")
        (key, value), = entry.items()
        if key == "start_state":
            if not isinstance(value, str) or not value:
                raise TransitionTableError(f"{item}: start_state must be a state label, got {value!r}")
            if start is not None:
                raise TransitionTableError(f"{item}: start_state given twice ({start!r}, {value!r})")
            start = value
        elif key == "outcomes":
            if not isinstance(value, list) or not all(isinstance(v, str) and v for v in value):
                raise TransitionTableError(f"{item}: outcomes must be a list of names, got {value!r}")
            outcomes = tuple(value)
        elif key == "state":
            spec = _parse_state(value, item)
            if spec.label in states:
                raise TransitionTableError(f"{item}: state {spec.label!r} is defined twice")
            states[spec.label] = spec
        else:
            raise TransitionTableError(f"{item}: unknown key {key!r}; expected start_state, outcomes or state")
    if start is None:
        raise TransitionTableError(f"{where}: no start_state entry")
    if not states:
        raise TransitionTableError(f"{where}: no state entries")
    table = TransitionTable(start, states, outcomes, where)
    _check_table(table)
    return table


def _parse_state(value: Any, item: str) -> StateSpec:
    if not isinstance(value, dict):
        raise TransitionTableError(f"{item}: a state must be a mapping, got {value!r}")
    allowed = {"state_label", "label", "descriptive_name", "description", "transitions"}
    extra = sorted(set(value) - allowed)
    if extra:
        raise TransitionTableError(f"{item}: unknown field(s) {', '.join(extra)}; "
                                   f"allowed: {', '.join(sorted(allowed))}")
    label = value.get("state_label", value.get("label"))
    if not isinstance(label, str) or not label:
        raise TransitionTableError(f"{item}: state_label is missing or not a string")
    description = value.get("descriptive_name", value.get("description", ""))
    if not isinstance(description, str):
        raise TransitionTableError(f"{item}: description of {label!r} must be a string")
    transitions = value.get("transitions")
    if not isinstance(transitions, dict) or not transitions:
        raise TransitionTableError(f"{item}: state {label!r} has no transitions mapping (outcome: next state)")
    clean: dict[str, str] = {}
    for outcome, target in transitions.items():
        if not isinstance(outcome, str) or not isinstance(target, str) or not target:
            raise TransitionTableError(f"{item}: state {label!r} transition {outcome!r}: {target!r} must map an "
                                       "outcome name to a state label")
        clean[outcome] = target
    return StateSpec(label, description.strip(), clean)


def _check_table(table: TransitionTable) -> None:
    problems = []
    if table.start_state not in table.states:
        problems.append(f"start_state {table.start_state!r} is not a defined state")
    for spec in table.states.values():
        for outcome, target in spec.transitions.items():
            if target not in table.states and target not in table.outcomes:
                problems.append(f"state {spec.label!r} outcome {outcome!r} goes to unknown state {target!r}")
    clash = sorted(set(table.outcomes) & set(table.states))
    if clash:
        problems.append(f"outcome(s) {', '.join(clash)} are also state labels")
    if table.start_state in table.states:
        seen: set[str] = set()
        todo = [table.start_state]
        while todo:
            label = todo.pop()
            if label in seen or label not in table.states:
                continue
            seen.add(label)
            todo.extend(table.states[label].transitions.values())
        unreachable = [label for label in table.states if label not in seen]
        if unreachable:
            problems.append(f"unreachable state(s) from {table.start_state!r}: {', '.join(unreachable)}")
    if problems:
        raise TransitionTableError(f"{table.source}: " + "; ".join(problems))


def load_transitions(source: str | Path | list) -> TransitionTable:
    """Load and validate a table from a YAML file path, or from already-parsed data (a list)."""
    if isinstance(source, list):
        return _parse(source, "transitions")
    path = Path(source)
    try:
        data = read_yaml(path)
    except ConfigError as err:
        raise TransitionTableError(str(err)) from None
    return _parse(data, str(path))


def build_state_machine(table: TransitionTable, states: Mapping[str, State], outcomes: tuple[str, ...] = (),
                        remappings: Mapping[str, Mapping[str, str]] | None = None,
                        log=None) -> StateMachine:
    """Build a StateMachine from a table and the state objects, checking that they fit each other.

    ``outcomes`` adds container outcomes to those of the table. Raises TransitionTableError naming
    every mismatch.
    """
    problems = []
    missing_impl = [label for label in table.states if label not in states]
    if missing_impl:
        problems.append(f"no implementation for state(s) {', '.join(missing_impl)}")
    unused = [label for label in states if label not in table.states]
    if unused:
        problems.append(f"state(s) {', '.join(unused)} are implemented but not in the table")
    for label, spec in table.states.items():
        state = states.get(label)
        if state is None:
            continue
        declared = set(state.outcomes)
        unknown = [o for o in spec.transitions if o not in declared and o != ERROR_OUTCOME]
        if unknown:
            problems.append(f"state {label!r}: unknown outcome(s) {', '.join(map(repr, unknown))} "
                            f"(it declares {', '.join(state.outcomes)})")
        missing = [o for o in state.outcomes if o not in spec.transitions]
        if missing:
            problems.append(f"state {label!r}: missing transition(s) for outcome(s) {', '.join(map(repr, missing))}")
    if problems:
        raise TransitionTableError(f"{table.source}: " + "; ".join(problems))
    machine = StateMachine(tuple(dict.fromkeys((*table.outcomes, *outcomes))) or ("done",), log=log)
    for label, spec in table.states.items():
        machine.add(label, states[label], spec.transitions, (remappings or {}).get(label), spec.description)
    machine.set_initial_state(table.start_state)
    machine.check()
    return machine
