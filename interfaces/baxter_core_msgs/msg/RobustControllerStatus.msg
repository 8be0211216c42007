# Status of one of the robot's built-in robust controllers.
bool isEnabled      # the controller is running
int32 complete      # one of the constants below
int32 NOT_COMPLETE = 0
int32 COMPLETE_W_FAILURE = 1
int32 COMPLETE_W_SUCCESS = 2
string controlUid   # identifies the run
bool timedOut
string[] errorCodes
string[] labels
