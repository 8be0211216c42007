"""The plant session's ports in ROS (:class:`eyeinhand.harvest.plant_session.PlantPorts`), for application_control.

Subscribed
    ``detections`` (eyeinhand/FruitDetections): every fruit region of each image (remap to the detector's);
    ``<world_model_node>/map`` (eyeinhand/WorldMap, latched): the stems of the map.
Services used
    ``<world_model_node>/query`` (eyeinhand/QueryWorldMap), ``<world_model_node>/set_status``
    (eyeinhand/SetFruitStatus); the harvest action: ``harvest_service`` (std_srvs/Trigger, the simulator's)
    or ``gripper_command`` on ``robot/end_effector/right_gripper/command`` (baxter_core_msgs/EndEffectorCommand).
Parameters: config/plant_session.yaml (the node's private parameters).
"""
from __future__ import annotations

import math
import threading

import numpy as np
import rospy
from baxter_core_msgs.msg import EndEffectorCommand
from std_srvs.srv import Trigger

from eyeinhand.harvest import plant_session
from eyeinhand.harvest.plant_session import MapFruit, Region, Regions
from eyeinhand.harvest.ports import HarvestFault
from eyeinhand.msg import FruitDetections, WorldMap
from eyeinhand.srv import QueryWorldMap, SetFruitStatus

GRIPPER_COMMAND_TOPIC = "robot/end_effector/right_gripper/command"


def regions_from_msg(msg: FruitDetections) -> Regions:
    """eyeinhand/FruitDetections -> Regions; entries with a non-finite value or mismatched arrays are left out."""
    count = min(len(msg.centre_x), len(msg.centre_y), len(msg.area_px), len(msg.bbox_x), len(msg.bbox_y),
                len(msg.bbox_width), len(msg.bbox_height), len(msg.ripeness))
    regions = []
    for i in range(count):
        values = (msg.centre_x[i], msg.centre_y[i], msg.area_px[i], msg.bbox_x[i], msg.bbox_y[i], msg.bbox_width[i],
                  msg.bbox_height[i])
        if all(math.isfinite(v) for v in values) and msg.area_px[i] > 0:
            regions.append(Region((msg.centre_x[i], msg.centre_y[i]), msg.area_px[i],
                                  (int(msg.bbox_x[i]), int(msg.bbox_y[i]), int(msg.bbox_width[i]),
                                   int(msg.bbox_height[i])), msg.ripeness[i]))
    return Regions(msg.header.stamp.to_sec(), tuple(regions), int(msg.image_width) or 640,
                   int(msg.image_height) or 480)


class RosPlantPorts(plant_session.PlantPorts):
    """The world map, every region and the harvest action over ROS; RosPorts calls :meth:`init_plant`."""

    def init_plant(self, plant: dict) -> None:
        self.plant = plant
        self.plant_services: list[str] = []  # resolved names ColdBoot waits for (set when the session is wired)
        self._plant_lock = threading.Lock()
        self._regions: Regions | None = None
        self._stems: list = []
        node = plant["world_model_node"].rstrip("/")
        self.query_service_name, self.status_service_name = f"{node}/query", f"{node}/set_status"
        self.query_service = rospy.ServiceProxy(self.query_service_name, QueryWorldMap)
        self.status_service = rospy.ServiceProxy(self.status_service_name, SetFruitStatus)
        self.harvest_service = rospy.ServiceProxy(plant["harvest_service"], Trigger)
        self.gripper_pub = rospy.Publisher(GRIPPER_COMMAND_TOPIC, EndEffectorCommand, queue_size=1)
        rospy.Subscriber("detections", FruitDetections, self._on_regions, queue_size=1)
        rospy.Subscriber(f"{node}/map", WorldMap, self._on_map, queue_size=1)

    def _on_regions(self, msg: FruitDetections) -> None:
        regions = regions_from_msg(msg)
        with self._plant_lock:
            self._regions = regions

    def _on_map(self, msg: WorldMap) -> None:
        stems = [(np.array([s.start.x, s.start.y, s.start.z]), np.array([s.end.x, s.end.y, s.end.z]), s.radius)
                 for s in msg.stems]
        with self._plant_lock:
            self._stems = stems

    def _call(self, proxy, name: str, *args):
        try:
            proxy.wait_for_service(self.plant["service_timeout_s"])
            return proxy(*args)
        except (rospy.ROSException, rospy.ServiceException) as err:
            raise HarvestFault(f"{name}: {err} (is the node serving it alive?)") from None

    def map_fruits(self) -> list[MapFruit]:
        response = self._call(self.query_service, self.query_service_name, [])
        if response.error:
            raise HarvestFault(f"{self.query_service_name}: {response.error}")
        return [MapFruit(f.id, np.array([f.position.x, f.position.y, f.position.z]), f.radius, f.ripeness, f.status,
                         f.confirmed) for f in response.fruits]

    def map_stems(self):
        with self._plant_lock:
            return list(self._stems)

    def set_fruit_status(self, fruit_id: int, status: str, reason: str = "") -> None:
        response = self._call(self.status_service, self.status_service_name, fruit_id, status, reason)
        if not response.success:
            raise HarvestFault(f"{self.status_service_name}: fruit {fruit_id} not {status}: {response.error}")

    def harvest(self) -> tuple[bool, str]:
        if self.plant["harvest_action"] == "sim":
            response = self._call(self.harvest_service, self.plant["harvest_service"])
            return bool(response.success), response.message
        self.gripper_pub.publish(EndEffectorCommand(command=self.plant["gripper_command"],
                                                    args=self.plant["gripper_args"], sender=rospy.get_name()))
        self.sleep(self.plant["gripper_time_s"])
        return True, f"gripper command {self.plant['gripper_command']!r} sent"

    def latest_regions(self) -> Regions | None:
        with self._plant_lock:
            return self._regions
