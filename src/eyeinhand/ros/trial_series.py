"""The run of ``eyeinhand harvest-series``: many harvest trials in one ROS graph, with a reset between them.

The first trial starts harvest_sim.launch on a private master exactly as ``eyeinhand harvest`` does
(:func:`eyeinhand.ros.harvest_runner.run_cycle`) and runs its cycle. Every later trial, with the state machine
back in Ready:

1. sets the application's trial parameters (``approach_max_speed_mps``, ``track_target``: the trial's, else
   config/application_control.yaml's) on the parameter server;
2. suspends robot_control_right_arm (``~suspend`` true: no joint commands, so nothing pulls the arm back),
   resets the simulator (``/sim/reset_scene``: the trial's scene file, written with its seed and push as
   ``eyeinhand harvest`` writes it), waits until its own clock has passed the reset by ``RESUME_LAG_S``, and
   resumes robot_control (it holds the arm where the first joint state after the resume puts it);
3. resets the application (``application_control_node/reset``: the parameters read again, the scene's plant
   position and home pose, the userdata and inputs of the previous cycle dropped);
4. forgets the monitor's records from before the reset, starts a recorder for the trial's bag when asked and
   runs the cycle, scored by the same code as a fresh run.

Each trial's ``cpu_s`` is the CPU of the graph's processes and this one from the start of its reset (for the
first: the start of the run) to its cycle's end; ``total_wall_time_s`` likewise. A series ends early (the
caller runs the remaining trials in a new one) when a reset is refused or the graph cannot go on (roslaunch
exited, the machine is not back in Ready): :class:`SeriesBroken` after the results so far.
"""
from __future__ import annotations

import shutil
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from eyeinhand.errors import EyeInHandError
from eyeinhand.eval.harvest import scene_launch_args, settings
from eyeinhand.harvest import settings as application_settings
from eyeinhand.processes import shielded
from eyeinhand.ros.harvest_runner import (
    Run,
    check_trial,
    finish,
    free_port,
    launch_command,
    score_cycle_run,
    start_graph,
    start_recording,
)

APPLICATION = "/application_control_node"
ARM = "/robot_control_right_arm"
RESUME_LAG_S = 0.1   # sim time after the reset before robot_control resumes: the last joint states of the old
                     # scene are then older than its resume, s
SERVICE_WAIT_S = 10.0  # wall time for a reset service to be there, s


class SeriesBroken(EyeInHandError):
    """The graph cannot run the next trial; the remaining trials need a new launch."""


def _call(name: str, srv_type, *args):
    import rospy

    try:
        rospy.wait_for_service(name, SERVICE_WAIT_S)
        return rospy.ServiceProxy(name, srv_type)(*args)
    except (rospy.ServiceException, rospy.ROSException) as err:
        raise SeriesBroken(f"{name}: {err}") from None


def reset_graph(monitor, scene_file: Path, approach_max_speed_mps: float | None = None,
                track_target: bool | None = None, clock_timeout_s: float = 30.0, defaults: dict | None = None) -> float:
    """Reset a running harvest graph for a trial on ``scene_file`` (steps 1-3 of the module docstring) and make
    ``monitor`` forget what came before; the sim time of the reset. SeriesBroken, naming the step, if one fails
    (a bad scene file changes nothing in the simulator and the application)."""
    import rospy
    from std_srvs.srv import SetBool

    from eyeinhand.srv import ResetScene

    defaults = defaults or application_settings.defaults()
    speed = defaults["approach_max_speed_mps"] if approach_max_speed_mps is None else approach_max_speed_mps
    rospy.set_param(f"{APPLICATION}/approach_max_speed_mps", float(speed))
    rospy.set_param(f"{APPLICATION}/track_target", bool(defaults["track_target"] if track_target is None
                                                        else track_target))
    answer = _call(f"{ARM}/suspend", SetBool, True)
    if not answer.success:
        raise SeriesBroken(f"{ARM}/suspend: {answer.message}")
    reset = _call("/sim/reset_scene", ResetScene, str(scene_file), -1)
    if not reset.success:
        _call(f"{ARM}/suspend", SetBool, False)  # the old scene goes on: the arm is held again
        raise SeriesBroken(f"/sim/reset_scene: {reset.message}")
    monitor.forget(reset.time_s)
    if not monitor.wait_until(lambda: monitor.now() >= reset.time_s + RESUME_LAG_S, clock_timeout_s):
        raise SeriesBroken(f"the sim clock did not pass the reset within {clock_timeout_s:.0f} s")
    answer = _call(f"{ARM}/suspend", SetBool, False)
    if not answer.success:
        raise SeriesBroken(f"{ARM}/suspend: {answer.message}")
    answer = _call(f"{APPLICATION}/reset", ResetScene, str(scene_file), -1)
    if not answer.success:
        raise SeriesBroken(f"{APPLICATION}/reset: {answer.message}")
    return reset.time_s


class Series:
    """One launch and its monitor; :meth:`trial` runs one trial (the first on the fresh launch)."""

    def __init__(self, workdir: Path, cfg: dict, timeout_s: float):
        self.workdir, self.cfg, self.timeout_s = workdir, cfg, timeout_s
        self.run: Run | None = None
        self.launch = None
        self.monitor = None
        self.count = 0
        self.defaults = application_settings.defaults()

    def _start(self, launch_args: list[str], trial: dict) -> None:
        self.run = Run(free_port(), self.workdir)
        cmd = launch_command(self.run.port, launch_args, approach_max_speed_mps=trial.get("approach_max_speed_mps"),
                             track_target=trial.get("track_target") is not False)
        self.launch = start_graph(self.run, cmd, self.cfg["master_timeout_s"], "eyeinhand_harvest")
        from eyeinhand.ros.harvest_monitor import CycleMonitor

        self.monitor = CycleMonitor()

    def _reset(self, scene_file: Path, trial: dict) -> None:
        if self.launch.poll() is not None:
            raise SeriesBroken(f"roslaunch exited: {self.run.tail('roslaunch', 5)}")
        if self.monitor.current() != "Ready":
            raise SeriesBroken(f"the state machine is in {self.monitor.current()}, not Ready")
        reset_graph(self.monitor, scene_file, trial.get("approach_max_speed_mps"), trial.get("track_target"),
                    self.cfg["start_timeout_s"], self.defaults)

    def trial(self, trial: dict) -> dict:
        """Run ``trial`` (scene, seed, record, push_cm, approach_max_speed_mps, track_target); its result."""
        scene_path = check_trial(trial["scene"], "servo")
        t0, cpu0 = time.monotonic(), self._cpu()
        folder = self.workdir / f"trial{self.count}"
        folder.mkdir()
        push_cm = trial.get("push_cm")
        launch_args, summary = scene_launch_args(scene_path, trial.get("seed"), folder, push_cm, "servo")
        if self.run is None:
            self._start(launch_args, trial)
        else:
            self._reset(Path(launch_args[0].split(":=", 1)[1]), trial)
        self.count += 1
        record = trial.get("record")
        if record:
            start_recording(self.run, record, {**summary, "strategy": "servo", "push_cm": push_cm},
                            self.cfg["recorder_timeout_s"], name=f"harvest_recorder_{self.count}")
        result = score_cycle_run(self.monitor, self.run, self.launch, self.cfg, self.timeout_s)
        cpu_s = round(self._cpu() - cpu0, 1)
        if record:
            self.run.end(f"harvest_recorder_{self.count}", self.cfg["stop_grace_s"])
        result = finish(result, summary, "servo", push_cm, t0, cpu_s, record)
        result["series_index"] = self.count - 1
        return result

    def _cpu(self) -> float:
        return (self.run.cpu_s() if self.run is not None else 0.0) + time.process_time()

    def close(self) -> None:
        import rospy

        if self.run is not None:
            rospy.signal_shutdown("series done")
            self.run.stop(self.cfg["stop_grace_s"])


def run_series(trials: list[dict], timeout_s: float, emit: Callable[[dict], None], keep_logs: bool = False) -> None:
    """Run ``trials`` in one graph, handing each result to ``emit`` as it comes; SeriesBroken when the graph
    cannot run the next (the results so far were emitted)."""
    for trial in trials:
        check_trial(trial["scene"], "servo")
    workdir = Path(tempfile.mkdtemp(prefix="eyeinhand-series-"))
    series = Series(workdir, settings(), timeout_s)
    try:
        for trial in trials:
            emit(series.trial(trial))
    finally:
        with shielded():
            series.close()
            if not keep_logs:
                shutil.rmtree(workdir, ignore_errors=True)
