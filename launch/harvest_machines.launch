<launch>
  <!-- harvest_sim.launch split over three machines, as on a real robot:
         robot:    baxter_sim, robot_state_publisher, robot_control_right_arm (the arm's own PC)
         vision:   image_acquisition_node, fruit_detection_node (the vision PC)
         planning: application_control_node, visual_servo_control_node
       Each group runs where its address says. roslaunch starts a group whose address is this machine's
       (localhost, the default, 127.x or any local address) here, without ssh; any other address over ssh
       with tools/env_loader.sh on that machine. The master runs where roslaunch runs: set ROS_MASTER_URI
       and ROS_IP (or ROS_HOSTNAME) to addresses the other machines reach (launch/README.md).
         roslaunch eyeinhand harvest_machines.launch vision_address:=192.168.1.20 -->
  <arg name="robot_address" default="localhost" doc="host of the robot group" />
  <arg name="vision_address" default="localhost" doc="host of the vision group" />
  <arg name="planning_address" default="localhost" doc="host of the planning group" />
  <arg name="user" default="" doc="ssh login on the remote machines; empty = ~/.ssh/config's, else yours" />
  <arg name="ssh_port" default="22" />
  <arg name="env_loader" default="$(find eyeinhand)/tools/env_loader.sh"
       doc="the env-loader's path on the remote machines (default: a checkout at the same path)" />
  <arg name="timeout" default="30" doc="s a remote roslaunch may take to start" />
  <arg name="scene" default="$(find eyeinhand)/config/scenes/default.yaml" doc="scene YAML (config/scenes/README.md)" />
  <arg name="auto_start" default="false" doc="start one cycle as soon as Ready is reached" />
  <arg name="real_time_factor" default="1.0" doc="1.0 = real time, 0 = as fast as possible" />
  <arg name="output" default="log" doc="screen or log" />

  <machine name="robot" address="$(arg robot_address)" env-loader="$(arg env_loader)" user="$(arg user)"
           ssh-port="$(arg ssh_port)" timeout="$(arg timeout)" />
  <machine name="vision" address="$(arg vision_address)" env-loader="$(arg env_loader)" user="$(arg user)"
           ssh-port="$(arg ssh_port)" timeout="$(arg timeout)" />
  <machine name="planning" address="$(arg planning_address)" env-loader="$(arg env_loader)" user="$(arg user)"
           ssh-port="$(arg ssh_port)" timeout="$(arg timeout)" />

  <include file="$(find eyeinhand)/launch/harvest_sim.launch">
    <arg name="scene" value="$(arg scene)" />
    <arg name="auto_start" value="$(arg auto_start)" />
    <arg name="real_time_factor" value="$(arg real_time_factor)" />
    <arg name="output" value="$(arg output)" />
    <arg name="robot_machine" value="robot" />
    <arg name="vision_machine" value="vision" />
    <arg name="planning_machine" value="planning" />
  </include>
</launch>
