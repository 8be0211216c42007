<launch>
  <!-- The whole-plant session on the simulated Baxter (issue 14): harvest_sim.launch with the plant
       session's transition table (config/transitions_plant.yaml) and the world model node, which maps
       every fruit region of every frame and keeps the map per plant in an SQLite file.
         roslaunch eyeinhand harvest_plant_sim.launch scene:=$(rospack find eyeinhand)/config/scenes/plant/plant.yaml
         rostopic pub -1 /state_machine_start std_msgs/String start
       `eyeinhand harvest-plant` runs it headless on a private master. -->
  <arg name="scene" default="$(find eyeinhand)/config/scenes/plant/plant.yaml" doc="scene YAML (config/scenes/README.md)" />
  <arg name="plant_position" default="" doc="[x, y] of the stem in base, m; empty = config/application_control.yaml" />
  <arg name="home_pose" default="" doc="gripper home [x y z qx qy qz qw]; empty = config/application_control.yaml" />
  <arg name="plant_id" default="default" doc="key of the plant in the map file" />
  <arg name="db_path" default="~/.ros/eyeinhand/world_map.sqlite" doc="the world model's SQLite map file" />
  <arg name="approach_max_speed" default="" doc="largest scheduled approach speed, m/s; empty = config/application_control.yaml" />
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
  </include>

  <node name="world_model" pkg="eyeinhand" type="world_model" output="$(arg output)">
    <rosparam command="load" file="$(find eyeinhand)/config/world_model.yaml" />
    <param name="plant_id" value="$(arg plant_id)" />
    <param name="db_path" value="$(arg db_path)" />
    <remap from="fruit_detections" to="fruit_detection_node/detections" />
    <remap from="camera_info" to="camera/camera_info" />
  </node>
</launch>
