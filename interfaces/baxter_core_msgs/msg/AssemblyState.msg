# Enable / e-stop state of the whole robot (published on /robot/state).
bool ready     # enabled and ready to move (for example not homing)
bool enabled   # motors enabled
bool stopped   # an e-stop is asserted
bool error     # some component reports an error
# State of the physical e-stop button:
uint8 estop_button
uint8 ESTOP_BUTTON_UNPRESSED = 0   # not stopped, button up
uint8 ESTOP_BUTTON_PRESSED = 1     # button held down
uint8 ESTOP_BUTTON_UNKNOWN = 2     # stop came from a source other than the button
uint8 ESTOP_BUTTON_RELEASED = 3    # button released but the robot is still stopped
# Who asserted the e-stop, when stopped is true:
uint8 estop_source
uint8 ESTOP_SOURCE_NONE = 0        # no e-stop
uint8 ESTOP_SOURCE_USER = 1        # the red button
uint8 ESTOP_SOURCE_UNKNOWN = 2     # unknown source
uint8 ESTOP_SOURCE_FAULT = 3       # a joint fault made the motor controller stop
uint8 ESTOP_SOURCE_BRAIN = 4       # the controller lost the heartbeat of the main computer
