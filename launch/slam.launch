<launch>
  <!-- Semi-dense SLAM on the rectified hand camera (paper 2.1.6, 4.3): lsd_slam + slam_bridge, optionally rviz.
         roslaunch eyeinhand slam.launch mode:=kinematic rviz:=true
       kinematic: poses from tf base -> eih_camera_optical, metric depth, fruit_depth for the servo node;
       monocular: LSD-SLAM's relative scale (the cloud is then in lsd_slam_world, not base); with the default
         monocularInit two_view, poses start once the camera has moved enough for a two-view geometry.
       Parameters: config/lsd_slam.yaml, config/slam_bridge.yaml. -->
  <arg name="mode" default="kinematic" doc="kinematic | monocular" />
  <arg name="image" default="camera/image_rect_color" doc="rectified RGB image topic" />
  <arg name="camera_info" default="camera/camera_info" doc="its camera_info" />
  <arg name="rviz" default="false" doc="start rviz with config/harvest.rviz (needs a display)" />
  <arg name="output" default="log" doc="screen or log" />

  <node name="lsd_slam" pkg="eyeinhand" type="lsd_slam" output="$(arg output)">
    <rosparam command="load" file="$(find eyeinhand)/config/lsd_slam.yaml" />
    <param name="mode" value="$(arg mode)" />
    <remap from="image" to="$(arg image)" />
    <remap from="camera_info" to="$(arg camera_info)" />
  </node>

  <node name="slam_bridge" pkg="eyeinhand" type="slam_bridge" output="$(arg output)">
    <rosparam command="load" file="$(find eyeinhand)/config/slam_bridge.yaml" />
    <param name="metric" value="$(eval arg('mode') == 'kinematic')" />
    <param name="slam_frame" value="base" if="$(eval arg('mode') == 'kinematic')" />
    <param name="slam_frame" value="lsd_slam_world" unless="$(eval arg('mode') == 'kinematic')" />
    <param name="cloud_frame" value="lsd_slam_world" unless="$(eval arg('mode') == 'kinematic')" />
    <remap from="image" to="$(arg image)" />
    <remap from="camera_info" to="$(arg camera_info)" />
  </node>

  <node if="$(arg rviz)" name="rviz" pkg="rviz" type="rviz" args="-d $(find eyeinhand)/config/harvest.rviz" />
</launch>
