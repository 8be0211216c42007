"""States, userdata and the StateMachine container (SMACH-like, no ROS).

Semantics, in short:

* A :class:`State` declares its outcomes and the userdata keys it reads (``input_keys``) and
  writes (``output_keys``); :meth:`State.execute` returns one of its outcomes.
* A :class:`StateMachine` is a State whose ``execute`` runs children from the initial state,
  following ``transitions[label][outcome]`` to the next child or to one of the container's own
  outcomes, which ends the run. Children see the container's userdata through a
  :class:`Remapper` that only lets them read their input keys and write their output keys,
  renamed by the child's ``remapping`` (child key -> container key).
* Errors never hang the machine: an exception raised inside a child (or an undeclared outcome)
  becomes the outcome :data:`ERROR_OUTCOME`. The cause is stored in :attr:`StateMachine.last_error`
  and in the container's userdata key ``error_cause``. If the child has no ``error`` transition,
  the container itself ends with ``error`` when that is one of its outcomes, else
  :class:`FSMError` is raised to the caller.
* :meth:`StateMachine.request_preempt` reaches the running child (recursively through nested
  machines); :meth:`StateMachine.request_transition` preempts the running child and continues in
  a named state (the application's ``change_state``).
* Introspection: start, transition and termination callbacks, :meth:`StateMachine.active_path`
  and :meth:`StateMachine.to_dot`.
"""
from __future__ import annotations

import threading
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from eyeinhand.errors import EyeInHandError

ERROR_OUTCOME = "error"
PREEMPTED_OUTCOME = "preempted"
FORCED_OUTCOME = "forced"  # outcome label reported to transition callbacks for request_transition()


class FSMError(EyeInHandError):
    """The machine was built wrongly or a state failed with no error path to take."""


class UserData:
    """A plain key-value store shared by the states of one container."""

    def __init__(self, initial: Mapping[str, Any] | None = None):
        self._data: dict[str, Any] = dict(initial or {})
        self._lock = threading.RLock()

    def __getitem__(self, key: str) -> Any:
        with self._lock:
            try:
                return self._data[key]
            except KeyError:
                raise KeyError(f"userdata has no key {key!r}; keys: {', '.join(sorted(self._data)) or 'none'}") \
                    from None

    def __setitem__(self, key: str, value: Any) -> None:
        with self._lock:
            self._data[key] = value

    def __contains__(self, key: object) -> bool:
        with self._lock:
            return key in self._data

    def __getattr__(self, key: str) -> Any:
        if key.startswith("_"):
            raise AttributeError(key)
        try:
            return self[key]
        except KeyError as err:
            raise AttributeError(str(err)) from None

    def get(self, key: str, default: Any = None) -> Any:
        with self._lock:
            return self._data.get(key, default)

    def keys(self) -> list[str]:
        with self._lock:
            return list(self._data)

    def update(self, other: Mapping[str, Any]) -> None:
        with self._lock:
            self._data.update(other)

    def as_dict(self) -> dict[str, Any]:
        with self._lock:
            return dict(self._data)


class Remapper:
    """A child's view of its container's userdata: reads input keys, writes output keys, renamed."""

    def __init__(self, userdata: UserData, input_keys: Iterable[str], output_keys: Iterable[str],
                 remapping: Mapping[str, str] | None = None, owner: str = "state"):
        object.__setattr__(self, "_ud", userdata)
        object.__setattr__(self, "_inputs", frozenset(input_keys))
        object.__setattr__(self, "_outputs", frozenset(output_keys))
        object.__setattr__(self, "_map", dict(remapping or {}))
        object.__setattr__(self, "_owner", owner)

    def _outer(self, key: str) -> str:
        return self._map.get(key, key)

    def __getitem__(self, key: str) -> Any:
        if key not in self._inputs and key not in self._outputs:
            raise KeyError(f"{self._owner} reads userdata key {key!r} that is not among its input keys "
                           f"({', '.join(sorted(self._inputs)) or 'none'})")
        return self._ud[self._outer(key)]

    def __setitem__(self, key: str, value: Any) -> None:
        if key not in self._outputs:
            raise KeyError(f"{self._owner} writes userdata key {key!r} that is not among its output keys "
                           f"({', '.join(sorted(self._outputs)) or 'none'})")
        self._ud[self._outer(key)] = value

    def __contains__(self, key: object) -> bool:
        return (key in self._inputs or key in self._outputs) and self._outer(str(key)) in self._ud

    def __getattr__(self, key: str) -> Any:
        try:
            return self[key]
        except KeyError as err:
            raise AttributeError(str(err)) from None

    def __setattr__(self, key: str, value: Any) -> None:
        self[key] = value

    def get(self, key: str, default: Any = None) -> Any:
        return self[key] if key in self else default


class State:
    """Base class of every state. Subclasses implement :meth:`execute` and return an outcome.

    Long-running states should poll :meth:`preempt_requested` and return ``preempted`` (or another
    declared outcome) promptly when it is set.
    """

    def __init__(self, outcomes: Iterable[str], input_keys: Iterable[str] = (), output_keys: Iterable[str] = ()):
        self._outcomes = tuple(dict.fromkeys(outcomes))
        if not self._outcomes:
            raise FSMError(f"{type(self).__name__} declares no outcomes")
        self._input_keys = tuple(input_keys)
        self._output_keys = tuple(output_keys)
        self._preempt_event = threading.Event()

    # --- declarations -----------------------------------------------------------------------------
    def get_registered_outcomes(self) -> tuple[str, ...]:
        return self._outcomes

    @property
    def outcomes(self) -> tuple[str, ...]:
        return self._outcomes

    @property
    def input_keys(self) -> tuple[str, ...]:
        return self._input_keys

    @property
    def output_keys(self) -> tuple[str, ...]:
        return self._output_keys

    # --- behaviour --------------------------------------------------------------------------------
    def execute(self, userdata) -> str:
        raise NotImplementedError(f"{type(self).__name__}.execute is not implemented")

    # --- preemption -------------------------------------------------------------------------------
    def request_preempt(self) -> None:
        """Ask the state to stop as soon as it can."""
        self._preempt_event.set()

    def service_preempt(self) -> None:
        """Acknowledge (clear) a preemption request."""
        self._preempt_event.clear()

    def preempt_requested(self) -> bool:
        return self._preempt_event.is_set()

    def wait_preempt(self, timeout_s: float) -> bool:
        """Sleep up to ``timeout_s`` but wake at once on preemption; returns whether it was requested."""
        return self._preempt_event.wait(max(0.0, timeout_s))


class CallbackState(State):
    """A state whose behaviour is a function ``fn(userdata) -> outcome``."""

    def __init__(self, fn: Callable[[Any], str], outcomes: Iterable[str], input_keys: Iterable[str] = (),
                 output_keys: Iterable[str] = ()):
        super().__init__(outcomes, input_keys, output_keys)
        self._fn = fn

    def execute(self, userdata) -> str:
        return self._fn(userdata)


@dataclass(frozen=True)
class ErrorInfo:
    """Why a child took the error path."""

    state: str
    message: str
    exception: BaseException | None = None

    def __str__(self) -> str:
        return f"{self.state}: {self.message}"


@dataclass
class _Child:
    label: str
    state: State
    transitions: dict[str, str]
    remapping: dict[str, str]
    description: str


class StateMachine(State):
    """A container of states; itself a state, so it nests.

    Args:
        outcomes: the container's own outcomes (terminal targets of child transitions).
        input_keys/output_keys: keys copied from / to the parent's userdata when nested.
        log: optional ``fn(message)`` for callback failures (the core never prints).
    """

    def __init__(self, outcomes: Iterable[str], input_keys: Iterable[str] = (), output_keys: Iterable[str] = (),
                 log: Callable[[str], None] | None = None):
        super().__init__(outcomes, input_keys, output_keys)
        self.userdata = UserData()
        self._children: dict[str, _Child] = {}
        self._initial: str | None = None
        self._lock = threading.RLock()
        self._current: _Child | None = None
        self._forced: str | None = None
        self._running = False
        self._log = log or (lambda message: None)
        self._start_cbs: list[Callable[[str, Any], None]] = []
        self._transition_cbs: list[Callable[[str, str, str], None]] = []
        self._termination_cbs: list[Callable[[str], None]] = []
        self.last_error: ErrorInfo | None = None

    # --- building ---------------------------------------------------------------------------------
    def add(self, label: str, state: State, transitions: Mapping[str, str], remapping: Mapping[str, str] | None = None,
            description: str = "") -> None:
        """Add a child under ``label`` with ``transitions`` outcome -> child label or container outcome."""
        if not isinstance(state, State):
            raise FSMError(f"state {label!r} is a {type(state).__name__}, not an eyeinhand.fsm.State")
        if label in self._children:
            raise FSMError(f"state {label!r} is added twice")
        if label in self.outcomes:
            raise FSMError(f"state label {label!r} collides with a container outcome")
        self._children[label] = _Child(label, state, dict(transitions), dict(remapping or {}), description)
        if self._initial is None:
            self._initial = label

    def set_initial_state(self, label: str) -> None:
        if label not in self._children:
            raise FSMError(f"initial state {label!r} is not a state of this machine; states: "
                           f"{', '.join(self._children) or 'none'}")
        self._initial = label

    @property
    def initial_state(self) -> str | None:
        return self._initial

    @property
    def states(self) -> dict[str, State]:
        return {label: child.state for label, child in self._children.items()}

    def transitions_of(self, label: str) -> dict[str, str]:
        return dict(self._children[label].transitions)

    def description_of(self, label: str) -> str:
        return self._children[label].description

    def check(self) -> None:
        """Raise FSMError naming every unknown target, undeclared or unmapped outcome, unreachable state."""
        problems: list[str] = []
        if self._initial is None:
            raise FSMError("state machine has no states")
        for child in self._children.values():
            declared = set(child.state.outcomes) | {ERROR_OUTCOME}  # the error path is always allowed
            for outcome, target in child.transitions.items():
                if outcome not in declared:
                    problems.append(f"state {child.label!r} has a transition for unknown outcome {outcome!r} "
                                    f"(declared: {', '.join(child.state.outcomes)})")
                if target not in self._children and target not in self.outcomes:
                    problems.append(f"state {child.label!r} outcome {outcome!r} goes to unknown state {target!r}")
            for outcome in child.state.outcomes:
                if outcome not in child.transitions:
                    problems.append(f"state {child.label!r} has no transition for its outcome {outcome!r}")
        reachable = self._reachable()
        unreachable = [label for label in self._children if label not in reachable]
        if unreachable:
            problems.append(f"unreachable state(s) from {self._initial!r}: {', '.join(unreachable)}")
        if problems:
            raise FSMError("; ".join(problems))

    def _reachable(self) -> set[str]:
        seen: set[str] = set()
        todo = [self._initial] if self._initial else []
        while todo:
            label = todo.pop()
            if label in seen or label not in self._children:
                continue
            seen.add(label)
            todo.extend(self._children[label].transitions.values())
        return seen

    # --- introspection ----------------------------------------------------------------------------
    def register_start_cb(self, cb: Callable[[str, Any], None]) -> None:
        """``cb(label, userdata)`` before each child starts."""
        self._start_cbs.append(cb)

    def register_transition_cb(self, cb: Callable[[str, str, str], None]) -> None:
        """``cb(from_label, outcome, to)`` after each child ends; ``to`` is a label or container outcome."""
        self._transition_cbs.append(cb)

    def register_termination_cb(self, cb: Callable[[str], None]) -> None:
        """``cb(outcome)`` when the container ends."""
        self._termination_cbs.append(cb)

    def _notify(self, cbs, *args) -> None:
        for cb in list(cbs):
            try:
                cb(*args)
            except Exception as err:  # an observer must never break the machine
                self._log(f"introspection callback {getattr(cb, '__name__', cb)!r} failed: {err}")

    @property
    def is_running(self) -> bool:
        return self._running

    def current_label(self) -> str | None:
        with self._lock:
            return self._current.label if self._current else None

    def active_path(self) -> list[str]:
        """Labels from this container down to the innermost running state."""
        with self._lock:
            child = self._current
        if child is None:
            return []
        path = [child.label]
        if isinstance(child.state, StateMachine):
            path += child.state.active_path()
        return path

    def to_dot(self, name: str = "state_machine") -> str:
        """The graph in Graphviz DOT: states as boxes (the running one filled), outcomes as ellipses."""
        lines = [f'digraph "{name}" {{', "  rankdir=LR;", '  node [fontname="Helvetica"];']
        lines += self._dot_body(prefix="", indent="  ")
        lines.append("}")
        return "\n".join(lines) + "\n"

    def _dot_body(self, prefix: str, indent: str) -> list[str]:
        lines = []
        current = self.current_label()
        for outcome in self.outcomes:
            lines.append(f'{indent}"{prefix}{outcome}" [shape=ellipse, label="{outcome}", style=bold];')
        for child in self._children.values():
            node = f"{prefix}{child.label}"
            if isinstance(child.state, StateMachine):
                lines.append(f'{indent}subgraph "cluster_{node}" {{')
                lines.append(f'{indent}  label="{child.label}";')
                lines += child.state._dot_body(prefix=node + "/", indent=indent + "  ")
                lines.append(f"{indent}}}")
                lines.append(f'{indent}"{node}" [shape=box, style=dashed, label="{child.label}"];')
            else:
                style = ', style=filled, fillcolor="palegreen"' if child.label == current else ""
                tooltip = child.description.replace('"', "'")
                lines.append(f'{indent}"{node}" [shape=box{style}, tooltip="{tooltip}"];')
            if child.label == self._initial:
                lines.append(f'{indent}"{prefix}__start" [shape=point];')
                lines.append(f'{indent}"{prefix}__start" -> "{node}";')
        for child in self._children.values():
            for outcome, target in child.transitions.items():
                lines.append(f'{indent}"{prefix}{child.label}" -> "{prefix}{target}" [label="{outcome}"];')
        return lines

    # --- preemption and forced transitions --------------------------------------------------------
    def request_preempt(self) -> None:
        """Preempt the container and whatever child is running (recursively)."""
        super().request_preempt()
        with self._lock:
            child = self._current
        if child is not None:
            child.state.request_preempt()

    def request_transition(self, label: str) -> None:
        """Stop the running child and continue in ``label`` (raises FSMError for an unknown label)."""
        if label not in self._children:
            raise FSMError(f"cannot change to unknown state {label!r}; states: {', '.join(self._children)}")
        with self._lock:
            self._forced = label
            child = self._current
        if child is not None:
            child.state.request_preempt()

    # --- running ----------------------------------------------------------------------------------
    def execute(self, parent_userdata=None) -> str:
        """Run from the initial state until a container outcome; returns it."""
        self.check()
        if parent_userdata is not None:
            for key in self.input_keys:
                if key in parent_userdata:
                    self.userdata[key] = parent_userdata[key]
        self._running = True
        try:
            outcome = self._run()
        finally:
            self._running = False
            with self._lock:
                self._current = None
        if parent_userdata is not None:
            for key in self.output_keys:
                if key in self.userdata:
                    parent_userdata[key] = self.userdata[key]
        self._notify(self._termination_cbs, outcome)
        return outcome

    def _run(self) -> str:
        label = self._initial
        while True:
            with self._lock:
                if self._forced is not None:
                    label, self._forced = self._forced, None
                child = self._children[label]
                self._current = child
            if self.preempt_requested() and PREEMPTED_OUTCOME in self.outcomes:
                self.service_preempt()
                return PREEMPTED_OUTCOME
            child.state.service_preempt()
            self._notify(self._start_cbs, label, self.userdata)
            outcome = self._execute_child(child)
            child.state.service_preempt()
            with self._lock:
                forced, self._forced = self._forced, None
            if forced is not None:
                self._notify(self._transition_cbs, label, FORCED_OUTCOME, forced)
                label = forced
                continue
            if self.preempt_requested() and PREEMPTED_OUTCOME in self.outcomes:
                self.service_preempt()
                self._notify(self._transition_cbs, label, outcome, PREEMPTED_OUTCOME)
                return PREEMPTED_OUTCOME
            target = child.transitions.get(outcome)
            if target is None:
                # only the error path can be unmapped here: check() guarantees the declared ones
                if ERROR_OUTCOME in self.outcomes:
                    self._notify(self._transition_cbs, label, outcome, ERROR_OUTCOME)
                    return ERROR_OUTCOME
                raise FSMError(f"state {label!r} failed ({self.last_error}) and has no {ERROR_OUTCOME!r} transition")
            self._notify(self._transition_cbs, label, outcome, target)
            if target in self.outcomes and target not in self._children:
                return target
            label = target

    def _execute_child(self, child: _Child) -> str:
        view = Remapper(self.userdata, child.state.input_keys, child.state.output_keys, child.remapping,
                        owner=f"state {child.label!r}")
        try:
            outcome = child.state.execute(view)
        except Exception as err:  # the error path: any failure inside a state
            self._record_error(child.label, f"{type(err).__name__}: {err}", err)
            return ERROR_OUTCOME
        if outcome not in child.state.outcomes:
            self._record_error(child.label, f"returned undeclared outcome {outcome!r} "
                                            f"(declared: {', '.join(child.state.outcomes)})")
            return ERROR_OUTCOME
        return outcome

    def _record_error(self, label: str, message: str, err: BaseException | None = None) -> None:
        self.last_error = ErrorInfo(label, message, err)
        self.userdata["error_cause"] = str(self.last_error)
        self._log(f"state {label!r} failed: {message}")
