"""Look-and-move: the open-loop baseline the paper argues against (section 1: "sense, then move blind").

One sensing step at the view ScanPlant chose, then one open-loop MoveArm to the stand-off in front of
the fruit as estimated from that single frame; no further sensing. Routed in by
config/transitions_look_and_move.yaml (ScanPlant's ``fruit found`` -> LookAndMove) without code changes
to the other states; it uses the servo's depth estimate (HarvestState.depth_estimate) so that only the control
strategy differs.

Definitions:

* sensing frame: the first FruitFeatures stamped after the arm arrived at ``best_pose`` that shows
  the fruit (``found`` and ``size_px >= min_fruit_area_px``); none within ``lost_timeout_s`` ->
  ``fruit lost``;
* fruit estimate: the camera pose at that frame's stamp, the ray through the fruit's centre of
  gravity, scaled to the depth Z of HarvestState.depth_estimate (metric fruit_depth when published,
  else from the apparent size), i.e. p_cam = Z [(u - cx) / fx, (v - cy) / fx, 1];
* target: the camera ``nominal_fruit_radius_m + standoff_m`` before the estimated centre, on the line
  from the sensing camera to it, looking at it. When the robot's IK rejects that pose (the fruit is
  near the arm's reach), the target backs off along the line in ``look_and_move_backoff_step_m``
  steps up to ``look_and_move_max_backoff_m``: the open-loop counterpart of the servo stopping at
  full extension.
"""
from __future__ import annotations

import math

import numpy as np

from eyeinhand.harvest import geometry
from eyeinhand.harvest.base import PREEMPTED, HarvestState


class LookAndMove(HarvestState):
    """Moves to the best scan pose, senses the fruit once, then moves open loop to the stand-off."""

    def __init__(self, ports, cfg):
        super().__init__(ports, cfg, ["goal reached", "fruit lost", "goal not reached", PREEMPTED],
                         input_keys=["best_pose"], output_keys=["servo_result", "error_cause"])

    def execute(self, ud) -> str:
        t_start = self.ports.now()
        result = self.move(ud.best_pose, "LookAndMove sensing pose")
        if result.preempted:
            return PREEMPTED
        if not result.reached:
            ud.error_cause = f"LookAndMove: sensing pose not reached: {result.message}"
            return "goal not reached"
        sensed = self.sense()
        if sensed is None:
            if self.stopping():
                return PREEMPTED
            ud.error_cause = f"LookAndMove: fruit not seen at the sensing pose within {self.cfg['lost_timeout_s']} s"
            return "fruit lost"
        features, camera = sensed
        fx, cx, cy = self.ports.camera_intrinsics()
        depth, source = self.depth_estimate(features, fx)
        fruit = self.fruit_estimate(camera, features.cog_x, features.cog_y, depth, fx, cx, cy)
        target, backoff = self.standoff_target(camera, fruit)
        if target is None:
            ud.error_cause = (f"LookAndMove: no reachable stand-off within {self.cfg['look_and_move_max_backoff_m']} m "
                              "of the estimated fruit")
            return "goal not reached"
        self.ports.log("info", f"LookAndMove: fruit estimated at {np.round(fruit, 3).tolist()} (depth {depth:.3f} m, "
                               f"{source}); moving open loop" + (f", backed off {backoff:.3f} m" if backoff else ""))
        result = self.move(target, "LookAndMove approach")
        if result.preempted:
            return PREEMPTED
        if not result.reached:
            ud.error_cause = f"LookAndMove: stand-off pose not reached: {result.message}"
            return "goal not reached"
        err_px = math.hypot(features.cog_x - cx, features.cog_y - cy)
        ud.servo_result = {"reason": "look-and-move: open-loop move to the estimated stand-off",
                           "pixel_error_px": err_px, "coverage": features.coverage, "depth_m": depth,
                           "depth_source": source, "backoff_m": backoff, "servo_time_s": self.ports.now() - t_start}
        return "goal reached"

    def sense(self):
        """(features, base_T_camera at their stamp) of the first frame showing the fruit, or None."""
        arrival = self.ports.now()
        tip_T_cam = self.ports.hand_eye()
        period = 1.0 / self.cfg["feature_rate_hz"]
        while self.ports.now() - arrival <= self.cfg["lost_timeout_s"]:
            if self.stopping():
                return None
            features = self.ports.latest_features()
            if (features is not None and features.stamp_s > arrival and features.found
                    and features.size_px >= self.cfg["min_fruit_area_px"]):
                pose = self.ports.endpoint_at(features.stamp_s)
                if pose is not None:
                    return features, pose @ tip_T_cam
            self.ports.sleep(period)
        return None

    @staticmethod
    def fruit_estimate(camera: np.ndarray, u: float, v: float, depth_m: float, fx: float, cx: float,
                       cy: float) -> np.ndarray:
        """The fruit centre in base: camera point Z [(u - cx)/fx, (v - cy)/fx, 1] (fy = fx, as the servo)."""
        point = depth_m * np.array([(u - cx) / fx, (v - cy) / fx, 1.0])
        return camera[:3, :3] @ point + camera[:3, 3]

    def standoff_target(self, camera: np.ndarray, fruit: np.ndarray) -> tuple[np.ndarray | None, float]:
        """The gripper target at the stand-off before ``fruit`` (backed off until reachable) and the back-off, m."""
        cfg = self.cfg
        tip_T_cam = self.ports.hand_eye()
        direction = fruit - camera[:3, 3]
        direction = direction / np.linalg.norm(direction)
        standoff = cfg["nominal_fruit_radius_m"] + cfg["standoff_m"]
        step = cfg["look_and_move_backoff_step_m"]
        steps = int(math.floor(cfg["look_and_move_max_backoff_m"] / step + 1e-9))
        for k in range(steps + 1):
            end_camera = geometry.camera_looking_at(fruit - (standoff + k * step) * direction, fruit)
            tip = geometry.tip_for_camera(end_camera, tip_T_cam)
            if self.ports.reachable(tip):
                return tip, k * step
        return None, 0.0
