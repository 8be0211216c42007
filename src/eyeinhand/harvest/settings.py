"""The parameters of the application control node (defaults in config/application_control.yaml)."""
from __future__ import annotations

from pathlib import Path

from eyeinhand import config
from eyeinhand.config import Param
from eyeinhand.sim.scene import Scene

SPEC = [
    Param("transitions_file", str, "transition table; relative paths are under the package's config/"),
    Param("auto_start", bool, "start one cycle as soon as Ready is reached"),
    Param("required_nodes", list, "nodes ColdBoot waits for (resolved names)"),
    Param("required_services", list, "services ColdBoot waits for (resolved names)"),
    Param("required_topics", list, "topics that must have a publisher before Ready"),
    Param("coldboot_timeout_s", float, "ColdBoot gives up after this, naming what is missing, s", 0.5, 600.0),
    Param("coldboot_poll_s", float, "ColdBoot asks the master for what is missing at this period, s", 0.01, 5.0),
    Param("poll_period_s", float, "Ready and a pause poll for their end at this period, s", 0.001, 1.0),
    Param("scene_file", str, "scene YAML whose plant position and robot_home replace plant_position_m and "
          "home_pose; empty: those as given"),
    Param("plant_position_m", list, "stem position [x, y] in base, m (the operator places the plant there)"),
    Param("home_pose", list, "gripper home pose [x y z qx qy qz qw] in base; empty: computed from the plant"),
    Param("approach_origin_m", list, "[x, y] in base from which the plant is approached (right shoulder), m"),
    Param("scan_height_m", float, "height of the home pose and the scan plane in base, m", -0.5, 1.5),
    Param("home_distance_m", float, "camera distance in front of the stem at home (paper: 0.40), m", 0.1, 1.0),
    Param("scan_angles_deg", list, "scan waypoints: azimuths around the stem from the frontal view, or "
          "[azimuth, elevation] pairs, deg"),
    Param("move_timeout_s", float, "a MoveArm goal without a result after this is a fault, s", 1.0, 300.0),
    Param("feature_rate_hz", float, "rate at which features are taken during scan and servo, Hz", 1.0, 100.0),
    Param("feature_timeout_s", float, "no features for this long means the detection node is dead or slow, s",
          0.05, 10.0),
    Param("stale_features_s", float, "servo: no new features for this long -> the servo stream stops (the robot "
          "controller's damped stop) until they return, s", 0.01, 10.0),
    Param("controller_timeout_s", float, "servo and moves: robot_control_right_arm silent this long = dead -> "
          "Error, s",
          0.05, 10.0),
    Param("min_fruit_area_px", int, "smaller regions are not fruit, px", 1, 1000000),
    Param("servo_rate_hz", float, "visual servo loop rate (paper: 20), Hz", 1.0, 100.0),
    Param("forward_speed_mps", float, "forward motion along the camera axis (paper: 0.03), m/s", 0.0, 0.2),
    Param("approach_gain_per_s", float, "forward speed = this x the distance left to the stand-off (at least "
          "forward_speed_mps, at most approach_max_speed_mps); 0: forward_speed_mps throughout (paper), 1/s",
          0.0, 20.0),
    Param("approach_max_speed_mps", float, "largest scheduled forward speed, m/s", 0.0, 0.5),
    Param("forward_gate_px", float, "forward speed fades to 0 as the pixel error grows to this, px", 1.0, 1000.0),
    Param("centre_tolerance_px", float, "centred when the fruit's centre is this close to the image centre, px",
          1.0, 300.0),
    Param("stop_coverage", float, "at the stand-off when the fruit covers this fraction of the image", 0.05, 1.0),
    Param("standoff_m", float, "stop this far from the fruit surface when a metric depth is known, m", 0.0, 0.3),
    Param("nominal_fruit_radius_m", float, "sweet-pepper radius used for size-based depth, m", 0.01, 0.2),
    Param("max_servo_time_s", float, "visual servoing longer than this is a fault, s", 1.0, 600.0),
    Param("max_approach_m", float, "the camera travels at most this far during one servo, m", 0.05, 2.0),
    Param("lost_timeout_s", float, "fruit out of view this long during servo -> recovery, s", 0.05, 10.0),
    Param("recover_look_s", float, "time to look for the fruit at the last pose that saw it, s", 0.1, 10.0),
    Param("max_recoveries", int, "recovery attempts per cycle before Error", 0, 20),
    Param("track_target", bool, "servo and RecoverView refuse a region that jumped off the fruit followed "
          "(harvest/tracking.py)"),
    Param("track_max_shift", float, "a centre moving more than this x the fruit's apparent radius between frames is a "
          "jump", 0.01, 10.0),
    Param("track_min_shift_px", float, "... or more than this, whichever is larger, px", 0.0, 1000.0),
    Param("track_max_area_ratio", float, "an area growing or shrinking by more than this factor between frames is a "
          "jump", 1.01, 1000.0),
    Param("extension_window_s", float, "no progress along the camera axis over this window = fully extended, s",
          0.2, 10.0),
    Param("extension_min_progress_m", float, "progress below this in the window = fully extended, m", 0.0, 0.1),
    Param("translation_only", bool, "servo by translation only, keeping the approach orientation"),
    Param("max_goal_lead_m", float, "streamed servo goal leads the measured gripper by at most, m", 0.001, 0.5),
    Param("max_linear_speed_mps", float, "camera velocity saturation, linear, m/s", 0.001, 1.0),
    Param("max_angular_speed_radps", float, "camera velocity saturation, angular, rad/s", 0.001, 3.0),
    Param("extension_min_ratio", float, "progress below this fraction of the commanded = fully extended", 0.0, 1.0),
    Param("ik_failed_grace_s", float, "the controller reporting ik_failed this long = fully extended, s", 0.0, 5.0),
    Param("level_tilt_deg", float, "choose_view: a view whose optical axis is within this of horizontal is a level "
          "(paper) view, tried first, deg", 0.0, 90.0),
    Param("max_views_checked", int, "choose_view: views per group (level, tilted) considered, largest first",
          1, 100000),
    Param("max_candidates", int, "choose_view: at most this many views per group get an IK check", 1, 100),
    Param("candidate_spacing_m", float, "choose_view: a view whose camera is this close to a rejected one is "
          "skipped, m", 0.0, 1.0),
    Param("approach_step_m", float, "choose_view: with no stand-off reachable, approaches are checked in steps of "
          "this back along the line, m", 0.001, 0.2),
    Param("approach_steps", int, "choose_view: ... that many checks counting the stand-off", 1, 100),
    Param("triangulation_min_spread_deg", float, "choose_view: the fruit is triangulated from the views' rays when "
          "one is at least this far from their mean direction, deg", 0.0, 90.0),
    Param("frontal_cone_deg", float, "choose_view: with nothing reachable, a view within this of the home axis is "
          "frontal and preferred, deg", 0.0, 90.0),
    Param("look_and_move_backoff_step_m", float, "look-and-move: back-off step when the stand-off is out of reach, m",
          0.001, 0.1),
    Param("look_and_move_max_backoff_m", float, "look-and-move: largest back-off from the stand-off, m", 0.0, 0.5),
    Param("tf_timeout_s", float, "wait for the hand-eye transform, s", 0.01, 10.0),
    Param("endpoint_history", int, "endpoint states kept to look up the pose at a frame's stamp", 10, 100000),
    Param("fruit_depth_timeout_s", float, "a fruit_depth older than this is not used, s", 0.01, 10.0),
]


def defaults() -> dict:
    """The checked defaults of config/application_control.yaml."""
    return config.check(SPEC, config.defaults("application_control"), where="config/application_control.yaml",
                        allow_extra=True)


def merged(overrides: dict) -> dict:
    values = dict(config.defaults("application_control"))
    values.update(overrides)
    return config.check(SPEC, values, where="application_control", allow_extra=True)


def placed(cfg: dict) -> dict:
    """``cfg`` with plant_position_m and home_pose from the scene named in ``scene_file`` (the same when empty).

    The scene's robot_home, when it has none, leaves home_pose as it is. ConfigError names a bad scene.
    """
    if not cfg["scene_file"]:
        return cfg
    scene = Scene.load(Path(cfg["scene_file"]))
    out = dict(cfg, plant_position_m=[float(v) for v in scene.plant.position[:2]])
    if scene.robot_home is not None:
        out["home_pose"] = [float(v) for v in scene.robot_home]
    return out
