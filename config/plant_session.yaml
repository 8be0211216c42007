# The whole-plant session (src/eyeinhand/harvest/plant_session.py, config/transitions_plant.yaml): read by
# application_control_node as its private parameters (these are the defaults).
ripe_classes: [ripe]                 # ripeness classes of the fruit detector that are harvested
time_budget_s: 300.0                 # the session ends this long after its scan began (robot clock), s
max_attempts: 2                      # approaches to one fruit in one session (a retry takes another direction)
start_distance_m: 0.20               # an approach starts with the camera this far from the fruit centre, m
approach_azimuths_deg: [0.0, -20.0, 20.0, -35.0, 35.0]  # approach directions, about z from the straight-on
                                     # one (home camera to fruit), tried for reach and clearance, deg
stem_clearance_m: 0.02               # the camera's path from the start to the stand-off keeps this far from the
                                     # surface of every stem of the map and of every other fruit, m
pole_radius_m: 0.008                 # the pole at plant_position_m is a vertical stem this thick; 0 = not known, m
map_settle_s: 0.5                    # after the scan the world model gets this long to fuse the last frames, s
# MapPlant's scan waypoints, each [azimuth, height]: the camera on the circle through home about the stem,
# the azimuth from home's (deg, as application_control's scan_angles_deg), that much above home (negative:
# below, m), facing the stem horizontally; [0.0, 0.0] is home. The last, lower leg sees the low fruits whole
# (from home the bottom image border cuts a fruit hanging lower than about 0.11 m below the camera).
scan_waypoints: [[0.0, 0.0], [10.0, 0.0], [-10.0, 0.0], [0.0, -0.12]]
revisit_scan_waypoints: [[0.0, 0.0]] # the scan of a visit that starts from a stored map
rescan_waypoints: [[0.0, 0.0], [10.0, 0.0]]  # the scan when nothing is left to pick after a fruit came off since the
                                     # last scan (it may have hidden another); [] = never look again
acquire_gate_px: 120.0               # the target's first region: its centre within this of the map position's
                                     # projection (the map's error seen from the approach's start), px
target_gate_px: 60.0                 # then: its centre within this of the region tracked in the last frame, px
harvest_action: sim                  # sim: call harvest_service (the simulator detaches the fruit the camera is
                                     # centred on); gripper: send gripper_command (a real robot)
harvest_service: /sim/harvest        # sim: std_srvs/Trigger
gripper_command: grip                # gripper: baxter_core_msgs/EndEffectorCommand command
gripper_args: ""                     # gripper: its args (JSON)
gripper_time_s: 1.0                  # gripper: the harvest action takes this long, s
world_model_node: /world_model       # the world model node: its ~query, ~set_status services and ~map topic
service_timeout_s: 2.0               # wait for a world-model or harvest service at most this long, s
