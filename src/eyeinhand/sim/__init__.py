"""Simulation (ROS-free): the pybullet Baxter with its eye-in-hand camera and the sweet-pepper plant.

Public API (see :mod:`eyeinhand.sim.simulator` for the full description)::

    from eyeinhand.sim import Scene, Simulator, Kinematics
    sim = Simulator(Scene.load("config/scenes/default.yaml"))
    sim.step(dt); sim.set_joint_targets({...}); sim.joint_positions(); sim.camera_pose()
    rgb, depth = sim.render(); rgb, depth = sim.render_from(pose); sim.ik(p, q); sim.fk(q); sim.ground_truth()

Modules: ``description`` (the URDF generator), ``kinematics`` (numpy FK/IK), ``joints`` (velocity
limits and series-elastic dynamics), ``commands`` (Baxter's joint command semantics: modes, timeout,
speed ratio, input checks), ``scene`` (YAML scenes and their validation), ``plant`` (plant geometry),
``world`` (the pybullet bodies), ``events`` (timed scene pushes, pure Python), ``rendering`` (camera
images, effects, segmentation), ``simulator`` (the front: :class:`Simulator`, ground truth).
"""
from eyeinhand.sim.kinematics import IKResult, Kinematics
from eyeinhand.sim.scene import DEFAULT_SCENE, Scene
from eyeinhand.sim.simulator import GroundTruth, Simulator, load_params

__all__ = ["DEFAULT_SCENE", "GroundTruth", "IKResult", "Kinematics", "Scene", "Simulator", "load_params"]
