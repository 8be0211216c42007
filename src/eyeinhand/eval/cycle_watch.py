"""The runner's side of one harvest cycle, without ROS: the records a running harvest sends, and which of
them belong to the cycle the runner started.

:class:`eyeinhand.ros.harvest_monitor.CycleMonitor` feeds the records in from its subscribers and
sends the start request; everything else is here, so it is unit tested without a master:

* the cycle is the one the runner asked for: it begins with its own start event, the first state other
  than Ready stamped at or after the request (an earlier cycle, an Error -> Ready at start-up or a
  repeated Ready is never taken for it), and ends at the next Ready;
* a cycle that went through Error before Ready is a failed cycle whose problem is the Error's cause;
* at the end it waits (wall clock, bounded) for the ground truth stamped at or after the final Ready and,
  after a reached fruit, for that cycle's servo result, instead of sleeping: both come on other topics
  than the states and may arrive after the final Ready.
"""
from __future__ import annotations

import threading
import time
from collections.abc import Callable

from eyeinhand.eval.cycle_score import (
    APPROACH_STATES,
    FeatureSample,
    StateEvent,
    TruthSample,
    cycle_end,
    cycle_start,
    score_cycle,
)


class CycleWatch:
    """The records of a run under one condition, and bounded waits for the events of one cycle."""

    def __init__(self):
        self._lock = threading.Condition()
        self.states: list[StateEvent] = []
        self.truth: list[TruthSample] = []
        self.features: list[FeatureSample] = []
        self.focal: tuple[float, float] | None = None
        self.servo_result: dict | None = None
        self.servo_results = 0  # how many servo results have arrived
        self.requested_s: float | None = None  # sim time of the start request of the cycle being run
        self.since_s = -float("inf")  # records stamped before this belong to an earlier trial (forget)
        self.closed = False

    # --- records (called from the subscriber threads) --------------------------------------------
    def add_state(self, event: StateEvent) -> None:
        with self._lock:
            self.states.append(event)
            self._lock.notify_all()

    def add_truth(self, sample: TruthSample) -> None:
        with self._lock:
            if sample.time_s >= self.since_s:
                self.truth.append(sample)
            self._lock.notify_all()

    def add_feature(self, sample: FeatureSample) -> None:
        with self._lock:
            if sample.time_s >= self.since_s:
                self.features.append(sample)

    def set_servo_result(self, result: dict | None) -> None:
        with self._lock:
            self.servo_result = result
            self.servo_results += 1
            self._lock.notify_all()

    def set_focal(self, focal: tuple[float, float]) -> None:
        with self._lock:
            if self.focal is None:
                self.focal = focal

    def forget(self, since_s: float) -> None:
        """A new trial starts at sim time ``since_s`` in the same graph (a scene reset): the ground truth, the
        features and the servo result of the earlier ones are dropped, and so is whatever is stamped before
        ``since_s`` when it arrives; of the states only the last is kept (the machine is still in it)."""
        with self._lock:
            self.since_s = since_s
            self.states = self.states[-1:]
            self.truth = [s for s in self.truth if s.time_s >= since_s]
            self.features = [f for f in self.features if f.time_s >= since_s]
            self.servo_result = None
            self.requested_s = None

    def close(self) -> None:
        """No more records will come (shutdown): every wait returns False."""
        with self._lock:
            self.closed = True
            self._lock.notify_all()

    # --- the transport, provided by the ROS layer ------------------------------------------------
    def now(self) -> float:
        """The current sim time, s."""
        raise NotImplementedError

    def request_start(self) -> None:
        """Send one start request to the state machine."""
        raise NotImplementedError

    # --- waiting ---------------------------------------------------------------------------------
    def current(self) -> str | None:
        with self._lock:
            return self.states[-1].name if self.states else None

    def wait_until(self, predicate: Callable[[], bool], timeout_wall_s: float) -> bool:
        """Wait (wall clock) until ``predicate()`` holds (called under the lock); False on timeout or close."""
        deadline = time.monotonic() + timeout_wall_s
        with self._lock:
            while not predicate():
                remaining = deadline - time.monotonic()
                if remaining <= 0 or self.closed:
                    return False
                self._lock.wait(min(remaining, 0.2))
        return True

    def wait_for(self, predicate: Callable[[list[StateEvent]], bool], timeout_wall_s: float) -> bool:
        """Wait (wall clock) until ``predicate(states)`` holds; False on timeout or close."""
        return self.wait_until(lambda: predicate(self.states), timeout_wall_s)

    def start_cycle(self, timeout_wall_s: float) -> StateEvent | None:
        """Request a cycle (repeated each second) until its start event arrives; that event, or None.

        The start event is the first state other than Ready to arrive after the first request, found by
        arrival, not by stamp: each node stamps with the last /clock it has seen, so on a loaded machine the
        state machine's stamp of its reaction can be older than this node's clock when it asked.
        :attr:`requested_s` becomes the earlier of the two, so the stamp-based scorers find the same event.
        """
        deadline = time.monotonic() + timeout_wall_s
        with self._lock:
            requested, arrived = self.now(), len(self.states)

        def started() -> int | None:
            return next((i for i in range(arrived, len(self.states)) if self.states[i].name != "Ready"), None)

        while time.monotonic() < deadline and not self.closed:
            self.request_start()
            if self.wait_until(lambda: started() is not None, min(1.0, max(0.0, deadline - time.monotonic()))):
                with self._lock:
                    event = self.states[started()]
                    self.requested_s = min(requested, event.time_s)
                    return event
        self.requested_s = requested
        return None

    def run_cycle(self, ready_timeout_wall_s: float, cycle_timeout_wall_s: float, start_timeout_wall_s: float = 30.0,
                  settle_timeout_wall_s: float = 5.0) -> tuple[dict, str | None]:
        """Wait for Ready, start one cycle, wait until it is back in Ready; (score, problem or None).

        The problem is None for a cycle that ended in Ready without passing through Error.
        """
        if not self.wait_for(lambda s: bool(s) and s[-1].name == "Ready", ready_timeout_wall_s):
            return self.score(None), f"the state machine did not reach Ready within {ready_timeout_wall_s:.0f} s " \
                                     f"(last state {self.current()})"
        t_wall = time.monotonic()
        results_before = self.servo_results
        start = self.start_cycle(start_timeout_wall_s)
        if start is None:
            return self.score(None), f"the cycle did not start within {start_timeout_wall_s:.0f} s of sending 'start'"
        requested = self.requested_s

        def ended() -> bool:
            return cycle_end(self.states, cycle_start(self.states, requested)) is not None

        done = self.wait_until(ended, cycle_timeout_wall_s)
        wall = time.monotonic() - t_wall
        if not done:
            return self.score(wall), f"the cycle did not end within {cycle_timeout_wall_s:.0f} s (wall)"
        with self._lock:
            first = cycle_start(self.states, requested)
            end = cycle_end(self.states, first)
            cycle = self.states[first:end + 1]
        t_end = cycle[-1].time_s
        self.wait_until(lambda: any(s.time_s >= t_end for s in self.truth), settle_timeout_wall_s)
        if cycle[-2].name in APPROACH_STATES:  # its servo result is published on the transition to Ready
            self.wait_until(lambda: self.servo_results > results_before, settle_timeout_wall_s)
        errors = [s for s in cycle if s.name == "Error"]
        problem = f"Error: {errors[-1].description or 'unknown cause'}" if errors else None
        return self.score(wall), problem

    def score(self, wall_time_s: float | None) -> dict:
        """The score of the cycle started last (the first cycle in the records if none was started)."""
        with self._lock:
            states, truth, focal, features = list(self.states), list(self.truth), self.focal, list(self.features)
            servo, requested = self.servo_result, self.requested_s
        fx, fy = focal if focal is not None else (float("nan"), float("nan"))
        out = score_cycle(states, truth, fx, fy, wall_time_s, features, requested_s=requested)
        out["servo_result"] = servo
        return out
