<launch>
  <!-- Perception (paper Fig. 2): image_acquisition_node grabs, applies colour gains and rectifies;
       fruit_detection_node analyses the rectified stream and answers ~request_features.
       Defaults come from config/image_acquisition.yaml and config/fruit_detection.yaml; the arguments
       below override the usual ones. A detection_params file has the shape of config/fruit_detection.yaml
       and may give only what it changes (e.g. "detector: hsi_range"). -->
  <arg name="source" default="sim" doc="sim | opencv | bag | folder" />
  <arg name="camera_info_file" default="$(find eyeinhand)/config/camera/eih_camera.yaml" />
  <arg name="gains_file" default="$(find eyeinhand)/config/camera/gains.yaml" />
  <arg name="rate_hz" default="20.0" />
  <arg name="device" default="0" doc="opencv: device index or path" />
  <arg name="exposure_ms" default="50.0" doc="opencv: exposure, ms (paper: 50)" />
  <arg name="bag_file" default="" doc="bag: the .bag to replay" />
  <arg name="bag_topic" default="/cameras/right_hand_camera/image" />
  <arg name="folder" default="" doc="folder: directory of image files" />
  <arg name="detection_params" default="$(find eyeinhand)/config/fruit_detection.yaml" />

  <node name="image_acquisition_node" pkg="eyeinhand" type="image_acquisition_node" output="screen">
    <rosparam command="load" file="$(find eyeinhand)/config/image_acquisition.yaml" />
    <param name="source" value="$(arg source)" />
    <param name="camera_info_file" value="$(arg camera_info_file)" />
    <param name="gains_file" value="$(arg gains_file)" />
    <param name="rate_hz" value="$(arg rate_hz)" />
    <param name="device" type="str" value="$(arg device)" />
    <param name="exposure_ms" value="$(arg exposure_ms)" />
    <param name="bag_file" value="$(arg bag_file)" />
    <param name="bag_topic" value="$(arg bag_topic)" />
    <param name="folder" value="$(arg folder)" />
  </node>

  <node name="fruit_detection_node" pkg="eyeinhand" type="fruit_detection_node" output="screen">
    <rosparam command="load" file="$(arg detection_params)" />
    <remap from="image" to="camera/image_rect_color" />
  </node>
</launch>
