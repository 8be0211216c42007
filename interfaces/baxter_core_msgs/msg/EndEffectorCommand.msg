# A command to a gripper; command is one of the CMD_* strings.
uint32 id        # id of the target end effector
string command   # what to do
string CMD_NO_OP = no_op
string CMD_SET = set
string CMD_CONFIGURE = configure
string CMD_REBOOT = reboot
string CMD_RESET = reset
string CMD_CALIBRATE = calibrate
string CMD_CLEAR_CALIBRATION = clear_calibration
string CMD_PREPARE_TO_GRIP = prepare_to_grip
string CMD_GRIP = grip
string CMD_RELEASE = release
string CMD_GO = go
string CMD_STOP = stop
string args      # JSON-encoded arguments
string sender    # optional, echoed back in the state
uint32 sequence  # optional, echoed back in the state
