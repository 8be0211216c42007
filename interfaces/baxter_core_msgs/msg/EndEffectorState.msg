# Live state of a gripper. The uint8 flags are tri-state: STATE_FALSE, STATE_TRUE, STATE_UNKNOWN.
time timestamp   # when this state was sampled
uint32 id        # end effector id
uint8 STATE_FALSE = 0
uint8 STATE_TRUE = 1
uint8 STATE_UNKNOWN = 2
uint8 enabled
uint8 calibrated
uint8 ready      # ready for another command
uint8 moving
uint8 gripping
uint8 missed     # a grip/goto/set reached the end of travel
uint8 error
uint8 reverse    # reverse-grip mode
float32 position # percent of full opening: 0 closed, 100 open
float32 POSITION_CLOSED = 0.0
float32 POSITION_OPEN = 100.0
float32 force    # percent of the maximum force
float32 FORCE_MIN = 0.0
float32 FORCE_MAX = 100.0
string state            # JSON, anything else
string command          # the last command handled
string command_sender
uint32 command_sequence
