<launch>
  <!-- The whole harvest framework on the simulated Baxter (paper Fig. 2): the pybullet shim with
       Baxter's own ROS interface, robot_state_publisher, and every node of the framework.
         roslaunch eyeinhand harvest_sim.launch rviz:=true
         rostopic pub -1 /state_machine_start std_msgs/String start
       `eyeinhand harvest` and `make demo` run this launch file headless on a private master. -->
  <arg name="scene" default="$(find eyeinhand)/config/scenes/default.yaml" doc="scene YAML (config/scenes/README.md)" />
  <arg name="plant_position" default="" doc="[x, y] of the stem in base, m; empty = config/application_control.yaml" />
  <arg name="home_pose" default="" doc="gripper home [x y z qx qy qz qw]; empty = config/application_control.yaml" />
  <arg name="auto_start" default="false" doc="start one cycle as soon as Ready is reached" />
  <arg name="transitions" default="" doc="transition table under config/ (e.g. transitions_look_and_move.yaml); empty = config" />
  <arg name="approach_max_speed" default="" doc="largest scheduled approach speed, m/s; 0.03 = the paper's constant speed; empty = config/application_control.yaml" />
  <arg name="real_time_factor" default="1.0" doc="1.0 = real time, 0 = as fast as possible" />
  <arg name="renderer" default="auto" doc="auto, egl, tiny or gl (config/baxter_sim.yaml says what each is)" />
  <arg name="rviz" default="false" doc="start rviz (needs a display)" />
  <arg name="output" default="log" doc="screen or log" />
  <arg name="world_model" default="false" doc="start the world model (harvest_nodes.launch)" />
  <arg name="plant_id" default="" doc="world model: key of the plant in the map file; empty = config" />
  <arg name="map_file" default="" doc="world model: the SQLite map file; empty = config" />

  <!-- sim time: the cycle runs at real_time_factor (slower or faster than real time) -->
  <include file="$(find eyeinhand)/launch/baxter_sim.launch">
    <arg name="clock" value="sim" />
    <arg name="scene" value="$(arg scene)" />
    <arg name="real_time_factor" value="$(arg real_time_factor)" />
    <arg name="renderer" value="$(arg renderer)" />
    <arg name="output" value="$(arg output)" />
  </include>

  <include file="$(find eyeinhand)/launch/harvest_nodes.launch">
    <arg name="camera_source" value="sim" />
    <arg name="plant_position" value="$(arg plant_position)" />
    <arg name="home_pose" value="$(arg home_pose)" />
    <arg name="auto_start" value="$(arg auto_start)" />
    <arg name="transitions" value="$(arg transitions)" />
    <arg name="approach_max_speed" value="$(arg approach_max_speed)" />
    <arg name="output" value="$(arg output)" />
    <arg name="world_model" value="$(arg world_model)" />
    <arg name="plant_id" value="$(arg plant_id)" />
    <arg name="map_file" value="$(arg map_file)" />
  </include>

  <node if="$(arg rviz)" name="rviz" pkg="rviz" type="rviz" args="-f base" />
</launch>
