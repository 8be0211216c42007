"""eyeinhand: eye-in-hand sensing and visual servo control for harvesting robots in dense crops.

A replication of Barth, Hemming and van Henten (2016). The ROS-free core lives in the subpackages
named after the paper's sections; ``eyeinhand.ros`` is the only place that imports rospy.
"""

__version__ = "0.1.0"
