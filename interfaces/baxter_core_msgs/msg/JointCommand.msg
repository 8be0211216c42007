# Command for the joints of one limb; command[i] is for joint names[i], interpreted by mode.
# Must be repeated faster than the command timeout (0.2 s by default) or the arm holds position.
int32 mode
float64[] command   # rad (position modes), rad/s (velocity), Nm (torque)
string[] names
int32 POSITION_MODE=1
int32 VELOCITY_MODE=2
int32 TORQUE_MODE=3
int32 RAW_POSITION_MODE=4
