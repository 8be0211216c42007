"""Timed scene events (pure Python, no pybullet): when each push of a scene fires and how far it has moved.

An event (:class:`eyeinhand.sim.scene.Event`) pushes fruit ``fruit`` by ``offset_m`` over ``duration_s``
(linearly; at once when 0), starting ``delay_s`` after the application entered ``after_state`` (``delay_s``
after the scene started when ``after_state`` is ''). With ``within_m`` > 0 the delay counts from the first moment
after that at which the hand camera is within ``within_m`` of the fruit centre. Each event runs once.

:meth:`SceneEvents.step` returns the displacements to apply now; the simulator moves the bodies.
"""
from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from eyeinhand.sim.scene import Event


class SceneEvents:
    """The events of one scene and how far each has run. All positions in base, m; times in sim s."""

    def __init__(self, events: Sequence[Event], start_s: float = 0.0):
        self.events = list(events)
        self.start_s = start_s  # sim time the scene started at: an event without after_state counts from it
        self._state_entered: dict[str, float] = {}
        self._near: dict[int, float] = {}          # event -> sim time the camera first came within its within_m
        self._applied: dict[int, np.ndarray] = {}  # event -> offset applied so far
        self._done: set[int] = set()

    def notify_state(self, name: str, time_s: float) -> None:
        """The application entered state ``name`` at ``time_s`` (only the first entry counts)."""
        self._state_entered.setdefault(name, time_s)

    def step(self, time_s: float, camera_position: Callable[[], np.ndarray],
             fruit_position: Callable[[int], np.ndarray]) -> list[tuple[int, np.ndarray]]:
        """(fruit index, displacement (3,)) of every event that moves a fruit at ``time_s``.

        ``camera_position()`` and ``fruit_position(index)`` give the current positions; they are called
        only for an event waiting for the camera to come near."""
        moves = []
        for k, ev in enumerate(self.events):
            if k in self._done:
                continue
            t0 = self._state_entered.get(ev.after_state) if ev.after_state else self.start_s
            if t0 is None:
                continue
            if ev.within_m > 0.0:
                if k not in self._near:
                    if np.linalg.norm(fruit_position(ev.fruit) - camera_position()) > ev.within_m:
                        continue
                    self._near[k] = time_s
                t0 = self._near[k]
            start = t0 + ev.delay_s
            if time_s < start:
                continue
            frac = 1.0 if ev.duration_s <= 0 else min(1.0, (time_s - start) / ev.duration_s)
            offset = np.asarray(ev.offset_m, float) * frac
            moves.append((ev.fruit, offset - self._applied.get(k, np.zeros(3))))
            self._applied[k] = offset
            if frac >= 1.0:
                self._done.add(k)
        return moves
