"""Timed scene events without pybullet: when a push fires, how far it has moved the fruit, and that it runs once."""
import importlib
import sys

import numpy as np

from eyeinhand.sim.events import SceneEvents
from eyeinhand.sim.scene import Event

FRUITS = [np.array([1.0, -0.5, 0.2]), np.array([1.1, -0.4, 0.3])]


class Run:
    """Steps SceneEvents as the simulator does, applying the moves to two fruits; the camera stays put."""

    def __init__(self, *events, camera=(0.5, -0.5, 0.2)):
        self.events = SceneEvents(events)
        self.fruits = [f.copy() for f in FRUITS]
        self.camera = np.asarray(camera, float)
        self.time_s = 0.0
        self.camera_asked = 0

    def _camera(self):
        self.camera_asked += 1
        return self.camera

    def step(self, dt=0.01, until=None):
        end = self.time_s + dt if until is None else until
        while self.time_s < end - 1e-12:
            self.time_s = round(self.time_s + 0.01, 10)
            for index, delta in self.events.step(self.time_s, self._camera, lambda i: self.fruits[i]):
                self.fruits[index] = self.fruits[index] + delta

    def moved(self, index=0):
        return self.fruits[index] - FRUITS[index]


def push(offset=(0.0, 0.04, 0.0), after_state="VisualServo", delay_s=0.5, duration_s=0.2, within_m=0.0, fruit=0):
    return Event("push_fruit", fruit, offset, after_state, delay_s, duration_s, within_m)


def test_push_waits_for_its_state_then_its_delay_and_moves_linearly_once():
    run = Run(push())
    run.step(until=2.0)
    np.testing.assert_array_equal(run.moved(), 0.0)          # the state was never entered
    run.events.notify_state("VisualServo", run.time_s)
    run.step(until=2.5)
    np.testing.assert_array_equal(run.moved(), 0.0)          # still within delay_s
    run.step(until=2.6)
    np.testing.assert_allclose(run.moved(), [0.0, 0.02, 0.0], atol=1e-9)   # half-way through duration_s
    run.step(until=2.7)
    np.testing.assert_allclose(run.moved(), [0.0, 0.04, 0.0], atol=1e-12)
    run.events.notify_state("VisualServo", run.time_s)        # entering again neither restarts nor repeats it
    run.step(until=5.0)
    np.testing.assert_allclose(run.moved(), [0.0, 0.04, 0.0], atol=1e-12)
    np.testing.assert_array_equal(run.moved(1), 0.0)         # the other fruit never moves


def test_without_a_state_the_delay_counts_from_sim_time_zero_and_duration_0_moves_at_once():
    run = Run(push(after_state="", delay_s=0.3, duration_s=0.0, fruit=1))
    run.step(until=0.29)
    np.testing.assert_array_equal(run.moved(1), 0.0)
    run.step(until=0.3)
    np.testing.assert_allclose(run.moved(1), [0.0, 0.04, 0.0], atol=1e-12)


def test_within_m_waits_until_the_camera_comes_near_the_fruit():
    run = Run(push(within_m=0.2, delay_s=0.1, duration_s=0.0))
    run.step(until=1.0)
    assert run.camera_asked == 0                             # not asked before the state is entered
    run.events.notify_state("VisualServo", run.time_s)
    run.step(until=3.0)
    np.testing.assert_array_equal(run.moved(), 0.0)          # in the state, but the camera is 0.5 m away
    run.camera = FRUITS[0] + [-0.15, 0.0, 0.0]
    run.step()
    near = run.time_s
    run.camera = np.array([0.5, -0.5, 0.2])                  # leaving again does not cancel it
    run.step(until=near + 0.09)
    np.testing.assert_array_equal(run.moved(), 0.0)
    run.step(until=near + 0.1)
    np.testing.assert_allclose(run.moved(), [0.0, 0.04, 0.0], atol=1e-12)


def test_events_and_commands_need_no_pybullet(monkeypatch):
    for name in ("pybullet", "pybullet_utils", "pybullet_utils.bullet_client"):
        monkeypatch.setitem(sys.modules, name, None)            # importing them now fails
    for module in ("eyeinhand.sim.events", "eyeinhand.sim.commands", "eyeinhand.sim.joints"):
        monkeypatch.delitem(sys.modules, module, raising=False)
        importlib.import_module(module)
