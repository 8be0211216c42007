<?xml version="1.0"?>
<package format="3">
  <name>baxter_core_msgs</name>
  <version>1.2.0</version>
  <description>
    Baxter's message and service definitions, written for eyeinhand field-for-field after Rethink
    Robotics' baxter_core_msgs 1.2.0, so that their md5sums match and eyeinhand's nodes talk to a
    real Baxter unchanged.
  </description>
  <maintainer email="eyeinhand@example.org">eyeinhand developers</maintainer>
  <license>BSD</license>

  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>sensor_msgs</depend>
  <build_export_depend>message_runtime</build_export_depend>
  <exec_depend>message_runtime</exec_depend>
</package>
