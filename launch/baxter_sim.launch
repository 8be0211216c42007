<launch>
  <!-- The simulated Baxter alone: the pybullet shim (Baxter's own topics and IK service, the hand
       camera, /clock), robot_description (urdf/baxter.urdf with the eye-in-hand camera) and
       robot_state_publisher. Try it with rostopic/rosservice, e.g.
         rostopic echo -n1 /robot/limb/right/endpoint_state
         rosservice call /ExternalTools/right/PositionKinematicsNode/IKService ...
       Every parameter default is in config/baxter_sim.yaml. -->
  <arg name="scene" default="$(find eyeinhand)/config/scenes/default.yaml" doc="scene YAML (config/scenes/README.md)" />
  <arg name="real_time_factor" default="1.0" doc="1.0 = real time, 0 = as fast as possible" />
  <arg name="renderer" default="auto" doc="auto (EGL if it loads, else tiny), egl, tiny or gl (our OpenGL renderer)" />
  <arg name="start_enabled" default="true" doc="false = boot disabled like the real robot" />
  <arg name="output" default="log" doc="screen or log" />

  <param name="/use_sim_time" value="true" />
  <param name="robot_description" textfile="$(find eyeinhand)/urdf/baxter.urdf" />
  <param name="/rethink/software_version" value="1.2.0" />

  <node name="baxter_sim" pkg="eyeinhand" type="baxter_sim" output="$(arg output)" required="true">
    <rosparam command="load" file="$(find eyeinhand)/config/baxter_sim.yaml" />
    <param name="scene" value="$(arg scene)" />
    <param name="real_time_factor" value="$(arg real_time_factor)" />
    <param name="renderer" value="$(arg renderer)" />
    <param name="start_enabled" value="$(arg start_enabled)" />
  </node>

  <node name="robot_state_publisher" pkg="robot_state_publisher" type="robot_state_publisher" output="$(arg output)">
    <remap from="joint_states" to="/robot/joint_states" />
    <param name="publish_frequency" value="50.0" />
  </node>
</launch>
