<launch>
  <!-- The simulated Baxter alone: the pybullet shim (Baxter's own topics and IK service, the hand
       camera), robot_description (urdf/baxter.urdf with the eye-in-hand camera) and
       robot_state_publisher. Try it with rostopic/rosservice or Rethink's SDK, e.g.
         rostopic echo -n1 /robot/limb/right/endpoint_state
         rosservice call /ExternalTools/right/PositionKinematicsNode/IKService ...
       clock:=wall (default, for your own Baxter code) runs on real time like the robot, with no
       /clock and /use_sim_time false; clock:=sim (harvest_sim.launch, the benchmark) publishes its own
       /clock under /use_sim_time, so real_time_factor can run it slower or faster than real time.
       Every parameter default is in config/baxter_sim.yaml. -->
  <arg name="scene" default="$(find eyeinhand)/config/scenes/default.yaml" doc="scene YAML (config/scenes/README.md)" />
  <arg name="clock" default="wall" doc="wall (real time, wall-clock stamps, no /clock) or sim (own /clock, /use_sim_time)" />
  <arg name="real_time_factor" default="1.0" doc="clock:=sim only: 1.0 = real time, 0 = as fast as possible" />
  <arg name="renderer" default="auto" doc="auto (EGL if it loads, else tiny), egl, tiny or gl (our OpenGL renderer)" />
  <arg name="start_enabled" default="true" doc="false = boot disabled like the real robot" />
  <arg name="respawn" default="false" doc="true = roslaunch restarts robot_state_publisher when it dies (baxter_sim is required: its death ends the launch)" />
  <arg name="output" default="log" doc="screen or log" />
  <arg name="machine" default="" doc="the machine both nodes run on (declared by e.g. harvest_machines.launch); empty = this machine" />

  <param name="/use_sim_time" type="bool" value="$(eval arg('clock') == 'sim')" />
  <param name="robot_description" textfile="$(find eyeinhand)/urdf/baxter.urdf" />
  <param name="/rethink/software_version" value="1.2.0" />

  <node name="baxter_sim" pkg="eyeinhand" type="baxter_sim" machine="$(arg machine)" output="$(arg output)"
        required="true">
    <rosparam command="load" file="$(find eyeinhand)/config/baxter_sim.yaml" />
    <param name="scene" value="$(arg scene)" />
    <param name="clock" value="$(arg clock)" />
    <param name="real_time_factor" value="$(arg real_time_factor)" />
    <param name="renderer" value="$(arg renderer)" />
    <param name="start_enabled" value="$(arg start_enabled)" />
  </node>

  <node name="robot_state_publisher" pkg="robot_state_publisher" type="robot_state_publisher" machine="$(arg machine)"
        output="$(arg output)" respawn="$(arg respawn)">
    <remap from="joint_states" to="/robot/joint_states" />
    <param name="publish_frequency" value="50.0" />
  </node>
</launch>
