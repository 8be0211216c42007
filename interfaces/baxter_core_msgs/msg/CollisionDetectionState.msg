# Impact detection status of one limb.
std_msgs/Header header
bool collision_state   # true while an impact is detected
