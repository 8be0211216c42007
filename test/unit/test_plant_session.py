"""The whole-plant session's states against the kinematic fake world of test_harvest, with several fruits.

The fake camera projects every fruit still on the plant as a region with its ripeness; the fake map
holds the fruits a little off their true positions (the world model's fusion is tested in
test_world_model); the harvest action detaches the fruit the camera is centred on at the stand-off,
like the simulator's. The session decides from the map and the regions only.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from test_harvest import CX, CY, FX, FakeWorld, H, W, config

from eyeinhand.errors import ConfigError
from eyeinhand.geometry import invert
from eyeinhand.harvest import plant_session
from eyeinhand.harvest.machine import build_machine
from eyeinhand.harvest.plant_session import MapFruit, PlantPorts, Region, Regions, pick_region, segment_distance
from eyeinhand.harvest.ports import Features, HarvestFault

RIPE, UNRIPE = "ripe", "unripe"


class FakePlant(FakeWorld, PlantPorts):
    def __init__(self, fruits, stems=(), map_offset=(0.004, -0.003, 0.002)):
        super().__init__(fruit=fruits[0][0])
        self.fruits = [np.array(p, float) for p, _ in fruits]
        self.kinds = [k for _, k in fruits]
        self.detached: set[int] = set()
        self.status = {i + 1: "seen" for i in range(len(fruits))}
        self.map_offset = np.array(map_offset)
        self.stems = [(np.array(a, float), np.array(b, float), r) for a, b, r in stems]
        self.regions = None
        self.harvest_calls = []  # (fruit index nearest the axis, detached)
        self.status_log = []
        self.on_state = None  # called with (label, userdata) as each state starts
        self.renamed = {}  # map id -> the id the map gives that fruit now (a merge renumbered it)
        self.ghosts = []  # map hypotheses the world model did not confirm
        self.behind: set[int] = set()  # fruits the map does not hold (yet): hidden behind another

    # --- the camera: every fruit on the plant is a region ---------------------------------------------
    def _step(self, dt):
        super()._step(dt)
        if self.features is not None and self.features.stamp_s == self.t:
            self.regions = self._render_regions()

    def _render_regions(self) -> Regions:
        cam = self.pose @ self.tip_T_cam
        out = []
        for index, (centre, kind) in enumerate(zip(self.fruits, self.kinds)):
            if index in self.detached:
                continue
            p = invert(cam) @ np.append(centre, 1.0)
            d = float(np.linalg.norm(p[:3]))
            if p[2] <= self.radius or d <= self.radius:
                continue
            u, v = FX * p[0] / p[2] + CX, FX * p[1] / p[2] + CY
            r = FX * self.radius / math.sqrt(d * d - self.radius ** 2)
            x0, y0, x1, y1 = max(u - r, 0), max(v - r, 0), min(u + r, W), min(v + r, H)
            if x1 <= x0 or y1 <= y0:
                continue
            area = min(math.pi * r * r, (x1 - x0) * (y1 - y0))
            out.append(Region(((x0 + x1) / 2, (y0 + y1) / 2), area, (int(x0), int(y0), int(x1 - x0), int(y1 - y0)),
                              kind))
        return Regions(self.t, tuple(out), W, H)

    def latest_features(self):  # the one-fruit cycle's features: not used by the session
        return Features(self.t, False)

    # --- PlantPorts --------------------------------------------------------------------------------------
    def map_fruits(self):
        fruits = [MapFruit(self.renamed.get(i + 1, i + 1), self.fruits[i] + self.map_offset, self.radius,
                           self.kinds[i], self.status[i + 1], True) for i in range(len(self.fruits))
                  if i not in self.behind]
        return fruits + list(self.ghosts)

    def map_stems(self):
        return list(self.stems)

    def set_fruit_status(self, fruit_id, status, reason=""):
        # the world model resolves an id it merged away to the fruit that absorbed it
        fruit_id = {new: old for old, new in self.renamed.items()}.get(fruit_id, fruit_id)
        if fruit_id not in self.status:
            raise HarvestFault(f"no fruit {fruit_id} in the map")
        self.status[fruit_id] = status
        self.status_log.append((fruit_id, status, reason))

    def harvest(self):
        cam = self.pose @ self.tip_T_cam
        best = None
        for index, centre in enumerate(self.fruits):
            if index in self.detached:
                continue
            p = invert(cam) @ np.append(centre, 1.0)
            lateral = math.hypot(p[0], p[1])
            if p[2] > 0 and (best is None or lateral < best[1]):
                best = (index, lateral, float(np.linalg.norm(p[:3])) - self.radius)
        ok = best is not None and best[1] <= 0.010 and best[2] <= 0.060
        if ok:
            self.detached.add(best[0])
        self.harvest_calls.append((None if best is None else best[0], ok))
        return ok, "harvested" if ok else "not centred at the stand-off"

    def latest_regions(self):
        return self.regions


def plant_config(**plant):
    cfg = config(transitions_file="transitions_plant.yaml")
    cfg["plant"] = {**plant_session._defaults(), **plant}
    return cfg


def run_session(world, cfg=None, sessions=1):
    machine = build_machine(world, cfg or plant_config())
    trace, ready = [], {"n": 0}

    def on_start(label, ud):
        trace.append(label)
        if world.on_state is not None:
            world.on_state(label, ud)
        if label == "Ready":
            ready["n"] += 1
            if ready["n"] > sessions:
                world.stop = True
            else:
                world.start_requests.append("start")

    machine.register_start_cb(on_start)
    machine.execute()
    return trace


FRUITS = [((1.10, -0.50, 0.20), RIPE), ((1.10, -0.41, 0.26), RIPE), ((1.10, -0.58, 0.30), UNRIPE),
          ((1.10, -0.56, 0.13), RIPE), ((1.24, -0.50, 0.25), RIPE)]  # the last one hangs behind the pole


def camera_path(world):
    return [(pose @ world.tip_T_cam)[:3, 3] for _, pose in world.history]


def test_session_harvests_every_ripe_reachable_fruit_and_never_an_unripe_one():
    world = FakePlant(FRUITS)
    trace = run_session(world)
    assert world.detached == {0, 1, 3}
    assert all(world.kinds[i] == RIPE for i, _ in world.harvest_calls if i is not None)
    assert world.status[3] == "seen" and world.status[5] == "unreachable"
    assert trace.count("HarvestFruit") == 3 and "Error" not in trace
    # the pole stands at plant_position_m: no camera position of the whole session comes near it
    pole = np.array([1.17, -0.50])
    assert min(np.linalg.norm(p[:2] - pole) for p in camera_path(world)) > 0.008 + 0.02


def test_no_approach_crosses_a_stem_of_the_map():
    stem = ((1.03, -0.41, 0.05), (1.03, -0.41, 0.45), 0.008)  # right in front of the second fruit
    world = FakePlant(FRUITS[:2], stems=[stem])
    run_session(world)
    assert world.detached == {0, 1}
    closest = min(segment_distance(p, p, stem[0], stem[1]) for p in camera_path(world))
    assert closest > stem[2]


def test_second_session_skips_harvested_fruit_and_scans_less():
    world = FakePlant(FRUITS[:4])
    run_session(world)
    first_end = world.t
    harvests = len(world.harvest_calls)
    world.kinds[2] = RIPE  # it ripened since
    world.stop, world.start_requests = False, ["start"]
    run_session(world)
    assert world.detached == {0, 1, 2, 3}
    assert len(world.harvest_calls) == harvests + 1  # only the new one: nothing harvested is attempted again
    assert world.t - first_end < 0.8 * first_end


def test_a_fruit_that_vanishes_mid_approach_is_marked_failed_and_the_session_goes_on():
    world = FakePlant(FRUITS[:2])
    gone = []

    def vanish_first_target(label, ud):  # it disappears (picked by hand, fell) a second into the approach
        if label == "ApproachFruit" and not gone:
            gone.append(ud["target_id"] - 1)
            world.events.append((world.t + 1.0, lambda w: w.detached.add(gone[0])))

    world.on_state = vanish_first_target
    trace = run_session(world)
    assert world.detached == {0, 1} and "MarkFailed" in trace and "Error" not in trace
    assert (gone[0] + 1, "failed") in [(i, status) for i, status, _ in world.status_log]
    assert len([ok for _, ok in world.harvest_calls if ok]) == 1


def test_the_session_follows_a_map_that_renumbers_and_never_approaches_unconfirmed_hypotheses():
    world = FakePlant(FRUITS[:4])

    def disturb(label, ud):  # the close views of the first approach merge fruit 2 into a new id, add ghosts
        if label == "ApproachFruit" and not world.renamed:
            world.renamed = {2: 17}
            world.ghosts = [MapFruit(30, world.fruits[3] + [0.0, 0.0, 0.045], 0.045, RIPE, "seen", False),
                            MapFruit(31, np.array([1.5, -0.5, 0.25]), 0.045, RIPE, "seen", False)]

    world.on_state = disturb
    trace = run_session(world)
    assert world.detached == {0, 1, 3} and "Error" not in trace
    assert world.status[2] == "harvested"  # recorded on the fruit's new id
    assert len(world.harvest_calls) == 3   # the ghosts, not confirmed by the world model, were never approached


def test_a_fruit_uncovered_by_a_harvest_is_found_by_looking_again():
    world = FakePlant(FRUITS[:2])
    world.behind = {1}  # behind fruit 0: the map gets it from a scan after fruit 0 came off
    scans = []

    def scan_reveals(label, ud):
        if label == "MapPlant":
            scans.append((world.t, sorted(world.detached), ud["session_start_s"]))
            if 0 in world.detached:
                world.behind.discard(1)

    world.on_state = scan_reveals
    trace = run_session(world)
    assert world.detached == {0, 1} and "Error" not in trace
    # the first scan, one after fruit 0 came off (it finds fruit 1), one after fruit 1 (nothing left): then Ready
    assert [d for _, d, _ in scans] == [[], [0], [0, 1]] and trace[-1] == "Ready"
    assert len({start for _, _, start in scans[1:]}) == 1  # looking again keeps the session's start (its budget)


def test_a_session_that_harvests_nothing_does_not_look_again():
    world = FakePlant([FRUITS[4]])  # behind the pole: no clear approach
    trace = run_session(world)
    assert trace.count("MapPlant") == 1 and world.detached == set() and world.status[1] == "unreachable"


def test_scan_waypoints_put_the_camera_around_and_below_home_facing_the_stem():
    home = plant_session.scan_waypoint_cameras(np.eye(4), [0.0, 0.0], [[0.0, 0.0]])[0]
    assert np.allclose(home, np.eye(4))
    home = np.eye(4)
    home[:3, :3] = [[0, 0, 1], [-1, 0, 0], [0, -1, 0]]  # optical z along base x, image down = -z
    home[:3, 3] = [0.7, -0.5, 0.3]
    low, side = plant_session.scan_waypoint_cameras(home, [1.1, -0.5], [[0.0, -0.12], [10.0, 0.05]])
    assert np.allclose(low[:3, 3], [0.7, -0.5, 0.18]) and np.allclose(low[:3, 2], [1.0, 0.0, 0.0])
    assert side[2, 3] == pytest.approx(0.35) and abs(side[2, 2]) < 1e-9          # higher, facing horizontally
    assert np.linalg.norm(side[:2, 3] - [1.1, -0.5]) == pytest.approx(0.4)       # on home's circle
    towards_stem = ([1.1, -0.5] - side[:2, 3]) / 0.4
    assert np.allclose(side[:2, 2], towards_stem)
    for bad in ([10.0], [95.0, 0.0], [0.0, 0.8], [0.0, float("nan")], "low"):
        with pytest.raises(ConfigError, match="scan (waypoint|angle)"):
            plant_session.scan_waypoint_cameras(home, [1.1, -0.5], [bad])


def test_budget_ends_the_session():
    world = FakePlant(FRUITS[:4])
    trace = run_session(world, plant_config(time_budget_s=5.0))  # the scan and the first approach take longer
    assert trace.count("HarvestFruit") == 1 and len(world.detached) == 1
    assert any("time budget of 5 s spent" in message for _, message in world.logs)


def test_pick_region_prefers_the_box_holding_the_point_then_the_nearest_in_the_gate():
    a = Region((100.0, 100.0), 900.0, (80, 80, 40, 40), RIPE)
    b = Region((160.0, 100.0), 900.0, (140, 80, 40, 40), RIPE)
    assert pick_region([a, b], (118.0, 100.0), 60.0) is a
    assert pick_region([a, b], (130.0, 100.0), 60.0) in (a, b)
    assert pick_region([a, b], (400.0, 400.0), 60.0) is None


@pytest.mark.parametrize("p0,p1,q0,q1,expected", [
    ((0, 0, 0), (1, 0, 0), (0.5, 1, -1), (0.5, 1, 1), 1.0),   # skew, closest inside both
    ((0, 0, 0), (1, 0, 0), (2, 0, 0), (3, 0, 0), 1.0),        # collinear, apart
    ((0, 0, 0), (1, 0, 0), (0.5, 0.3, 0), (0.5, 0.3, 0), 0.3),  # a point
    ((0, 0, 0), (1, 0, 0), (-1, 1, 0), (-1, 2, 0), math.sqrt(2)),  # ends nearest
])
def test_segment_distance(p0, p1, q0, q1, expected):
    assert segment_distance(p0, p1, q0, q1) == pytest.approx(expected)


def test_coldboot_waits_for_the_world_model_only_when_the_transitions_run_the_plant_session():
    plant = plant_session._defaults()
    assert plant_session.required_services(plant) == ["/world_model/query", "/world_model/set_status", "/sim/harvest"]
    assert plant_session.required_services({**plant, "harvest_action": "gripper"})[-1] == "/world_model/set_status"
    assert plant_session.uses_plant_session(["ColdBoot", "MapPlant", "SelectFruit"])
    assert not plant_session.uses_plant_session(["ColdBoot", "Ready", "MoveToHome", "VisualServo"])
