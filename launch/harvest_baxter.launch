<launch>
  <!-- The harvest framework on a real Baxter (RSDK 1.2) with the paper's USB colour camera on top of
       the right gripper: the same nodes as harvest_sim.launch, no simulator. Run it from a
       workstation whose ROS_MASTER_URI points at the robot, after `rosrun baxter_tools enable_robot.py -e`.
       robot_control_right_arm publishes the hand-eye transform right_gripper -> eih_camera_optical
       (config/robot_control.yaml: hand_eye_pose); calibrate the camera (eyeinhand calibrate-camera)
       and set config/image_acquisition.yaml's camera_info_file and device. -->
  <arg name="device" default="0" doc="V4L2 device of the USB camera (index or path)" />
  <arg name="plant_position" default="" />
  <arg name="home_pose" default="" />
  <arg name="auto_start" default="false" />
  <arg name="rviz" default="false" />
  <arg name="respawn" default="false" doc="true = a node of the framework that dies is restarted" />
  <arg name="speed_ratio" default="0.3" doc="MoveArm joint speed, fraction of the limits: the paper's 0.3 (Baxter's
       springy joints oversteer when fast); the simulator's 0.8 with its ringing damped is not tried on a real robot" />
  <include file="$(find eyeinhand)/launch/harvest_nodes.launch">
    <arg name="camera_source" value="opencv" />
    <arg name="camera_device" value="$(arg device)" />
    <arg name="plant_position" value="$(arg plant_position)" />
    <arg name="home_pose" value="$(arg home_pose)" />
    <arg name="auto_start" value="$(arg auto_start)" />
    <arg name="publish_hand_eye" value="true" />
    <arg name="respawn" value="$(arg respawn)" />
    <arg name="output" value="screen" />
  </include>
  <param name="robot_control_right_arm/speed_ratio" value="$(arg speed_ratio)" />
  <node if="$(arg rviz)" name="rviz" pkg="rviz" type="rviz" args="-d $(find eyeinhand)/config/harvest.rviz" />
</launch>
