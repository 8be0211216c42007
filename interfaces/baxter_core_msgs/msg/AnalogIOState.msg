# One analog input/output channel of the robot.
time timestamp      # when the value was sampled
float64 value       # channel value, in the channel's own unit
bool isInputOnly    # true when the channel cannot be written
