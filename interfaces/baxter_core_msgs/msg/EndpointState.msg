# Pose, velocity and wrench of a limb's endpoint (the <side>_gripper frame), expressed in base.
Header header
geometry_msgs/Pose pose       # m, unit quaternion
geometry_msgs/Twist twist     # m/s, rad/s
geometry_msgs/Wrench wrench   # N, Nm
