# Set a digital output.
string name   # channel name
bool value    # new value
