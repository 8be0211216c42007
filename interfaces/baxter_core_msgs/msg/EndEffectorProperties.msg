# Static description of a gripper.
uint32 id          # end effector id
uint8 ui_type      # kind of gripper, see below
uint8 NO_GRIPPER = 0
uint8 SUCTION_CUP_GRIPPER = 1
uint8 ELECTRIC_GRIPPER = 2
uint8 PASSIVE_GRIPPER = 3
string manufacturer
string product
string serial_number       # optional
string hardware_rev        # optional
string firmware_rev        # optional
string firmware_date       # optional
bool has_calibration
bool controls_grip
bool senses_grip
bool reverses_grip
bool controls_force
bool senses_force
bool controls_position
bool senses_position
string properties          # JSON, anything else
