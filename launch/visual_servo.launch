<launch>
  <!-- visual_servo_control_node alone: IBVS camera twist from the fruit feature (paper 2.1.4, 3.3.4).
       Remap its inputs onto the detector's and camera's topics; its output ~camera_twist feeds
       robot_control_right_arm's camera_twist. -->
  <arg name="features" default="fruit_detection_node/features" />
  <arg name="camera_info" default="camera/camera_info" />
  <arg name="fruit_depth" default="fruit_depth" />
  <arg name="backend" default="visp" doc="visp or numpy" />
  <node name="visual_servo_control_node" pkg="eyeinhand" type="visual_servo_control_node" output="screen">
    <rosparam command="load" file="$(find eyeinhand)/config/visual_servo_control.yaml" />
    <param name="backend" value="$(arg backend)" />
    <remap from="features" to="$(arg features)" />
    <remap from="camera_info" to="$(arg camera_info)" />
    <remap from="fruit_depth" to="$(arg fruit_depth)" />
  </node>
</launch>
