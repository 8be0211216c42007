<launch>
  <!-- The whole-plant session on the simulated Baxter (issue 14): harvest_sim.launch with the plant
       session's transition table (config/transitions_plant.yaml) and the world model, which maps every
       fruit region of every frame and keeps the map per plant in an SQLite file.
         roslaunch eyeinhand harvest_plant_sim.launch
         rostopic pub -1 /state_machine_start std_msgs/String start
       `eyeinhand harvest-plant` runs it headless on a private master. -->
  <arg name="scene" default="$(find eyeinhand)/config/scenes/plant/plant.yaml" doc="scene YAML (config/scenes/README.md)" />
  <arg name="plant_position" default="" doc="[x, y] of the stem in base, m; empty = config/application_control.yaml" />
  <arg name="home_pose" default="" doc="gripper home [x y z qx qy qz qw]; empty = config/application_control.yaml" />
  <arg name="plant_id" default="" doc="world model: key of the plant in the map file; empty = config" />
  <arg name="map_file" default="" doc="world model: the SQLite map file; empty = config" />
  <arg name="approach_max_speed" default="0.15" doc="largest scheduled approach speed, m/s (the measured option of config/application_control.yaml; one approach per fruit adds up over a plant); empty = that file's" />
  <arg name="real_time_factor" default="1.0" doc="1.0 = real time, 0 = as fast as possible" />
  <arg name="rviz" default="false" doc="start rviz (needs a display)" />
  <arg name="output" default="log" doc="screen or log" />

  <include file="$(find eyeinhand)/launch/harvest_sim.launch">
    <arg name="scene" value="$(arg scene)" />
    <arg name="plant_position" value="$(arg plant_position)" />
    <arg name="home_pose" value="$(arg home_pose)" />
    <arg name="transitions" value="transitions_plant.yaml" />
    <arg name="approach_max_speed" value="$(arg approach_max_speed)" />
    <arg name="real_time_factor" value="$(arg real_time_factor)" />
    <arg name="rviz" value="$(arg rviz)" />
    <arg name="output" value="$(arg output)" />
    <arg name="world_model" value="true" />
    <arg name="plant_id" value="$(arg plant_id)" />
    <arg name="map_file" value="$(arg map_file)" />
  </include>

  <!-- the session servos on ~detections (every region): at the servo's 20 Hz, as ~features -->
  <param name="fruit_detection_node/detections_max_rate_hz" value="20.0" />
</launch>
