# Several analog channels, names[i] belongs to states[i].
string[] names
AnalogIOState[] states
