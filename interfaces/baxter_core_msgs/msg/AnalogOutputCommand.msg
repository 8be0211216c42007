# Write an analog output channel.
string name    # channel name
uint16 value   # raw output value
