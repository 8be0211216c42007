"""When the simulated hand camera takes a frame (pure Python; the baxter_sim node asks at every step).

Rendering is most of the simulator's cost, so the camera renders only what someone can use: frames fall
due at the camera's rate on a fixed grid of sim time; while the application waits between cycles (its
state is one of ``idle_states``: ColdBoot, Ready) only every ``1 / idle_rate_hz`` s (0 = none), enough
for ColdBoot to see the detector's first features; and the node renders a due frame only while someone
subscribes to the images. Until the application has said a state (none runs, e.g. baxter_sim.launch
alone) the camera runs at its rate.
"""
from __future__ import annotations

import math

EPS_S = 1e-9  # sim-time sums of the step: a frame at t + 1e-9 >= due is due


class CameraSchedule:
    """Frame ticks at ``rate_hz`` (sim time), thinned to ``idle_rate_hz`` while the application is idle."""

    def __init__(self, rate_hz: float, idle_rate_hz: float, idle_states):
        self.period_s = 1.0 / rate_hz
        self.idle_period_s = 1.0 / idle_rate_hz if idle_rate_hz > 0 else math.inf
        self.idle_states = frozenset(idle_states)
        self.state: str | None = None
        self._next_s = 0.0         # the next tick of the full-rate grid
        self._last_s = -math.inf   # sim time of the last frame due

    def note_state(self, name: str) -> None:
        """The application entered state ``name``."""
        self.state = name

    @property
    def idle(self) -> bool:
        return self.state in self.idle_states

    def due(self, t: float) -> bool:
        """Whether a frame is due at sim time ``t``; the grid advances at each tick, taken or not, and never
        falls behind ``t`` by more than one period."""
        if t + EPS_S < self._next_s:
            return False
        self._next_s += self.period_s
        if self._next_s < t:
            self._next_s = t + self.period_s
        if self.idle and (math.isinf(self.idle_period_s) or t + EPS_S < self._last_s + self.idle_period_s):
            return False
        self._last_s = t
        return True
