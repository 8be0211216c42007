# One digital input/output (buttons, cuff sensors, lights).
int8 state          # OFF/ON or UNPRESSED/PRESSED
bool isInputOnly    # true when the channel cannot be written
int8 OFF = 0
int8 ON = 1
int8 PRESSED = 1
int8 UNPRESSED = 0
