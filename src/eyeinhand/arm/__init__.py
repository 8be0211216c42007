"""ROS-free motion maths of the robot control node (paper sections 2.1.5, 3.3.1).

* :mod:`~eyeinhand.arm.poses`: distances between poses and a look-at rotation (the rest of the pose
  maths is :mod:`eyeinhand.geometry`).
* :mod:`~eyeinhand.arm.trajectory`: joint-space point-to-point trajectories that respect per-joint
  velocity limits scaled by a speed ratio.
* :mod:`~eyeinhand.arm.servo`: camera-frame twist -> end-effector pose step through the hand-eye
  transform, twist saturation, and joint step limiting for servo streaming.
"""
