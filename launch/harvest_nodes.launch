<launch>
  <!-- The framework's nodes (paper Fig. 2), shared by harvest_sim.launch and harvest_baxter.launch.
       Every parameter comes from config/*.yaml; the args below only pick the camera source and tell
       the application where the plant stands (operator knowledge, never the fruit's position). -->
  <arg name="camera_source" default="sim" doc="image_acquisition_node source: sim | opencv | bag | folder" />
  <arg name="plant_position" default="" doc="[x, y] of the stem in base, m; empty = config/application_control.yaml" />
  <arg name="home_pose" default="" doc="gripper home [x y z qx qy qz qw] in base; empty = config" />
  <arg name="auto_start" default="false" doc="start one cycle as soon as Ready is reached" />
  <arg name="transitions" default="" doc="transition table under config/ (e.g. transitions_look_and_move.yaml); empty = config" />
  <arg name="approach_max_speed" default="" doc="largest scheduled approach speed, m/s; empty = config" />
  <arg name="track_target" default="" doc="true/false: VisualServo refuses a region that jumped off the fruit; empty = config" />
  <arg name="exposure_control" default="" doc="true/false: image_acquisition keeps the median brightness in a band by the exposure; empty = config/image_acquisition.yaml" />
  <arg name="publish_hand_eye" default="false" doc="robot_control publishes right_gripper -> eih_camera_optical" />
  <arg name="servo_backend" default="visp" doc="visual servo backend: visp or numpy" />
  <arg name="camera_device" default="0" doc="opencv source: V4L2 device (index or path)" />
  <arg name="respawn" default="false" doc="true = roslaunch restarts a node that dies (the next cycle succeeds once it is back)" />
  <arg name="slam" default="false" doc="also run lsd_slam in kinematic mode: the view planner's depth (transitions_views.yaml)" />
  <arg name="output" default="log" doc="screen or log" />
  <!-- <machine> names (declared by the including file, e.g. harvest_machines.launch); empty = this machine -->
  <arg name="robot_machine" default="" doc="machine of robot_control_right_arm" />
  <arg name="vision_machine" default="" doc="machine of image_acquisition_node and fruit_detection_node" />
  <arg name="planning_machine" default="" doc="machine of application_control_node and visual_servo_control_node" />
  <arg name="world_model" default="false" doc="start the world model, fed by fruit_detection_node/detections" />
  <arg name="plant_id" default="" doc="world model: key of the plant in the map file; empty = config" />
  <arg name="map_file" default="" doc="world model: the SQLite map file; empty = config" />

  <node name="image_acquisition_node" pkg="eyeinhand" type="image_acquisition_node" machine="$(arg vision_machine)"
        output="$(arg output)" respawn="$(arg respawn)">
    <rosparam command="load" file="$(find eyeinhand)/config/image_acquisition.yaml" />
    <param name="source" value="$(arg camera_source)" />
    <param name="device" type="str" value="$(arg camera_device)" />
    <param name="exposure_control" type="bool" value="$(arg exposure_control)" if="$(eval arg('exposure_control') != '')" />
  </node>

  <node name="fruit_detection_node" pkg="eyeinhand" type="fruit_detection_node" machine="$(arg vision_machine)"
        output="$(arg output)" respawn="$(arg respawn)">
    <rosparam command="load" file="$(find eyeinhand)/config/fruit_detection.yaml" />
    <remap from="image" to="camera/image_rect_color" />
  </node>

  <!-- The world model (issue 14): every fruit region of fruit_detection_node fused into a map of the plant. -->
  <node name="world_model" pkg="eyeinhand" type="world_model" machine="$(arg planning_machine)" output="$(arg output)"
        respawn="$(arg respawn)" if="$(arg world_model)">
    <rosparam command="load" file="$(find eyeinhand)/config/world_model.yaml" />
    <param name="plant_id" value="$(arg plant_id)" if="$(eval arg('plant_id') != '')" />
    <param name="db_path" value="$(arg map_file)" if="$(eval arg('map_file') != '')" />
    <rosparam param="plant_position_m" subst_value="true" if="$(eval arg('plant_position') != '')">$(arg plant_position)</rosparam>
    <remap from="fruit_detections" to="fruit_detection_node/detections" />
    <remap from="camera_info" to="camera/camera_info" />
  </node>

  <node name="visual_servo_control_node" pkg="eyeinhand" type="visual_servo_control_node" machine="$(arg planning_machine)"
        output="$(arg output)" respawn="$(arg respawn)">
    <rosparam command="load" file="$(find eyeinhand)/config/visual_servo_control.yaml" />
    <param name="backend" value="$(arg servo_backend)" />
    <remap from="features" to="fruit_detection_node/features" />
    <remap from="camera_info" to="camera/camera_info" />
  </node>

  <!-- camera_twist stays unconnected here: the application streams pose goals on /servo_set_goal.
       Remap it to visual_servo_control_node/camera_twist to let the servo node drive the arm directly. -->
  <node name="robot_control_right_arm" pkg="eyeinhand" type="robot_control_right_arm" machine="$(arg robot_machine)"
        output="$(arg output)" respawn="$(arg respawn)">
    <rosparam command="load" file="$(find eyeinhand)/config/robot_control.yaml" />
    <param name="publish_hand_eye" value="$(arg publish_hand_eye)" />
  </node>

  <!-- Kinematic SLAM's metric keyframes for the view planner's occupancy grid (no slam_bridge: the servo's
       depth stays as without it). -->
  <node if="$(arg slam)" name="lsd_slam" pkg="eyeinhand" type="lsd_slam" machine="$(arg planning_machine)"
        output="$(arg output)" respawn="$(arg respawn)">
    <rosparam command="load" file="$(find eyeinhand)/config/lsd_slam.yaml" />
    <param name="mode" value="kinematic" />
    <remap from="image" to="camera/image_rect_color" />
    <remap from="camera_info" to="camera/camera_info" />
  </node>

  <node name="application_control_node" pkg="eyeinhand" type="application_control_node" machine="$(arg planning_machine)"
        output="$(arg output)" required="false" respawn="$(arg respawn)">
    <rosparam command="load" file="$(find eyeinhand)/config/application_control.yaml" />
    <param name="auto_start" value="$(arg auto_start)" />
    <param name="transitions_file" value="$(arg transitions)" if="$(eval arg('transitions') != '')" />
    <param name="approach_max_speed_mps" type="double" value="$(arg approach_max_speed)" if="$(eval arg('approach_max_speed') != '')" />
    <param name="track_target" type="bool" value="$(arg track_target)" if="$(eval arg('track_target') != '')" />
    <rosparam param="plant_position_m" subst_value="true" if="$(eval arg('plant_position') != '')">$(arg plant_position)</rosparam>
    <rosparam param="home_pose" subst_value="true" if="$(eval arg('home_pose') != '')">$(arg home_pose)</rosparam>
    <remap from="features" to="fruit_detection_node/features" />
    <remap from="camera_info" to="camera/camera_info" />
    <remap from="request_servo_velocity_vector" to="visual_servo_control_node/request_servo_velocity_vector" />
    <remap from="detections" to="fruit_detection_node/detections" />
  </node>
</launch>
