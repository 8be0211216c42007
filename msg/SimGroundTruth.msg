# Ground truth of the simulated scene (baxter_sim), for evaluation only: no control node may read it.
Header header                    # stamp = sim time of the camera pose below; frame_id = base
string scene                     # name of the loaded scene
geometry_msgs/Point fruit_centre # centre of the target fruit in base, m (moves when the scene pushes it)
float64 fruit_radius             # half the target fruit's diameter, m
float64 visible_fraction         # visible fruit pixels / pixels the fruit would cover unoccluded, [0, 1]
bool fruit_in_view               # some of the fruit projects into the image, occluded or not
float64 fruit_distance           # camera origin to fruit centre, m
bool stem_contact                # the robot touches a hard obstacle (the pole or a fruit peduncle)
geometry_msgs/Pose camera_pose   # eih_camera_optical in base (z forward, x right, y down)
