"""The hand camera's frame schedule: the full rate on a fixed grid, the idle rate while the application waits."""
from eyeinhand.sim.camera_schedule import CameraSchedule

STEP_S = 0.005


def frames(schedule: CameraSchedule, start_s: float, end_s: float, states=None) -> list[float]:
    """Sim times of the frames due in steps of STEP_S over [start_s, end_s); ``states`` {time: state} say states."""
    out = []
    for k in range(round(start_s / STEP_S) + 1, round(end_s / STEP_S)):
        t = k * STEP_S
        for at, name in (states or {}).items():
            if abs(at - t) < 1e-9:
                schedule.note_state(name)
        if schedule.due(t):
            out.append(round(t, 6))
    return out


def test_without_an_application_the_camera_runs_at_its_rate():
    schedule = CameraSchedule(20.0, 2.0, ["ColdBoot", "Ready"])
    got = frames(schedule, 0.0, 1.0)
    assert len(got) == 20 and got[:3] == [0.005, 0.05, 0.1]


def test_idle_states_thin_the_frames_and_a_cycle_restores_the_rate_on_the_grid():
    schedule = CameraSchedule(20.0, 2.0, ["ColdBoot", "Ready"])
    got = frames(schedule, 0.0, 3.0, {0.005: "ColdBoot", 1.0: "Ready", 1.995: "MoveToHome"})
    idle = [t for t in got if t < 2.0]
    assert idle == [0.005, 0.55, 1.05, 1.55]      # 2 Hz on the 20 Hz grid, ColdBoot and Ready alike
    busy = [t for t in got if t >= 2.0]
    assert len(busy) == 20 and all(abs(t / 0.05 - round(t / 0.05)) < 1e-6 for t in busy)


def test_an_idle_rate_of_zero_takes_no_frame():
    schedule = CameraSchedule(20.0, 0.0, ["Ready"])
    schedule.note_state("Ready")
    assert frames(schedule, 0.0, 2.0) == []
    schedule.note_state("ScanPlant")
    assert len(frames(schedule, 2.0, 3.0)) == 20


def test_a_late_step_never_catches_up_in_a_burst():
    schedule = CameraSchedule(20.0, 2.0, [])
    assert schedule.due(0.005)
    assert schedule.due(0.5)          # 0.45 s late: one frame, not nine
    assert not schedule.due(0.505)
    assert schedule.due(0.55)
