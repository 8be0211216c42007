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
  <arg name="track_target" default="" doc="true/false: VisualServo refuses a region that jumped off the fruit; empty = config/application_control.yaml" />
  <arg name="exposure_control" default="" doc="true/false: image_acquisition keeps the median brightness in a band by the simulator's exposure; empty = config/image_acquisition.yaml" />
  <arg name="real_time_factor" default="1.0" doc="1.0 = real time, 0 = as fast as possible" />
  <arg name="renderer" default="auto" doc="auto, egl, tiny or gl (config/baxter_sim.yaml says what each is)" />
  <arg name="slam" default="false" doc="also run lsd_slam in kinematic mode (the view planner's map, transitions_views.yaml)" />
  <arg name="rviz" default="false" doc="start rviz with config/harvest.rviz (needs a display)" />
  <arg name="respawn" default="false" doc="true = a node that dies is restarted (the simulator is required: its death ends the launch)" />
  <arg name="output" default="log" doc="screen or log" />
  <arg name="robot_machine" default="" doc="machine names of the node groups (harvest_machines.launch declares them); empty = here" />
  <arg name="vision_machine" default="" />
  <arg name="planning_machine" default="" />
  <arg name="world_model" default="false" doc="start the world model (harvest_nodes.launch)" />
  <arg name="plant_id" default="" doc="world model: key of the plant in the map file; empty = config" />
  <arg name="map_file" default="" doc="world model: the SQLite map file; empty = config" />

  <!-- sim time: the cycle runs at real_time_factor (slower or faster than real time) -->
  <include file="$(find eyeinhand)/launch/baxter_sim.launch">
    <arg name="clock" value="sim" />
    <arg name="scene" value="$(arg scene)" />
    <arg name="real_time_factor" value="$(arg real_time_factor)" />
    <arg name="renderer" value="$(arg renderer)" />
    <arg name="respawn" value="$(arg respawn)" />
    <arg name="output" value="$(arg output)" />
    <arg name="machine" value="$(arg robot_machine)" />
  </include>

  <include file="$(find eyeinhand)/launch/harvest_nodes.launch">
    <arg name="camera_source" value="sim" />
    <arg name="plant_position" value="$(arg plant_position)" />
    <arg name="home_pose" value="$(arg home_pose)" />
    <arg name="auto_start" value="$(arg auto_start)" />
    <arg name="transitions" value="$(arg transitions)" />
    <arg name="approach_max_speed" value="$(arg approach_max_speed)" />
    <arg name="respawn" value="$(arg respawn)" />
    <arg name="track_target" value="$(arg track_target)" />
    <arg name="exposure_control" value="$(arg exposure_control)" />
    <arg name="slam" value="$(arg slam)" />
    <arg name="output" value="$(arg output)" />
    <arg name="robot_machine" value="$(arg robot_machine)" />
    <arg name="vision_machine" value="$(arg vision_machine)" />
    <arg name="planning_machine" value="$(arg planning_machine)" />
    <arg name="world_model" value="$(arg world_model)" />
    <arg name="plant_id" value="$(arg plant_id)" />
    <arg name="map_file" value="$(arg map_file)" />
  </include>

  <node if="$(arg rviz)" name="rviz" pkg="rviz" type="rviz" args="-d $(find eyeinhand)/config/harvest.rviz" />
</launch>
