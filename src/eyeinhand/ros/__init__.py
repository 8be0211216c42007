"""The ROS layer: node classes and message conversions. The only subpackage that imports rospy."""
