<?xml version="1.0"?>
<package format="3">
  <name>eyeinhand</name>
  <version>0.1.0</version>
  <description>
    Eye-in-hand sensing and visual servo control for harvesting robots in dense crops: a ROS 1
    replication of Barth, Hemming and van Henten (2016) with a simulated Baxter and sweet-pepper crop.
  </description>
  <maintainer email="eyeinhand@example.org">eyeinhand developers</maintainer>
  <license>BSD</license>

  <buildtool_depend>catkin</buildtool_depend>

  <build_depend>message_generation</build_depend>
  <build_export_depend>message_runtime</build_export_depend>
  <exec_depend>message_runtime</exec_depend>

  <depend>std_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>actionlib_msgs</depend>
  <depend>baxter_core_msgs</depend>

  <!-- the eyeinhand._visp module (cpp/): ViSP 3.5 (Debian libvisp-dev) and pybind11 -->
  <depend>visp</depend>
  <build_depend>pybind11-dev</build_depend>

  <!-- the ROS layer (src/eyeinhand/ros/, scripts/) and the launch files -->
  <exec_depend>rospy</exec_depend>
  <exec_depend>roslaunch</exec_depend>  <!-- eyeinhand demo/harvest run harvest_sim.launch -->
  <exec_depend>rosgraph</exec_depend>  <!-- eyeinhand harvest waits on the master -->
  <exec_depend>rosgraph_msgs</exec_depend>  <!-- baxter_sim publishes /clock -->
  <exec_depend>genpy</exec_depend>  <!-- image_acquisition: ROS stamps -->
  <exec_depend>actionlib</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>tf2_ros</exec_depend>
  <exec_depend>robot_state_publisher</exec_depend>
  <exec_depend>rosbag</exec_depend>  <!-- eyeinhand harvest record -->
  <exec_depend>topic_tools</exec_depend>  <!-- throttles the recorded camera images -->
  <exec_depend>rviz</exec_depend>  <!-- slam.launch rviz:=true, make rviz-snapshot -->

  <!-- Python packages of the core (requirements.txt pins the versions make setup installs) -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>  <!-- eyeinhand bench: the report's plots -->
  <exec_depend>python3-pybullet-pip</exec_depend>  <!-- the simulator; pip only -->
  <exec_depend>python3-rosbags-pip</exec_depend>  <!-- bag reading without ROS (camera bag source, score); pip only -->

  <test_depend>rostest</test_depend>
  <test_depend>rosbag</test_depend>  <!-- perception_acquisition.test writes its bag with rosbag -->
  <test_depend>camera_calibration</test_depend>  <!-- camera_calibration.test: the calibrator library commits -->
  <test_depend>rosnode</test_depend>  <!-- test_harvest checks the nodes that are up -->
  <test_depend>python3-pytest</test_depend>  <!-- test/unit -->
</package>
