# Arm-to-arm / body collision avoidance status of one limb.
std_msgs/Header header
bool other_arm               # the other arm is the obstacle
string[] collision_object    # non-empty while avoidance changes the commands
