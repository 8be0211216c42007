# Several digital channels, names[i] belongs to states[i].
string[] names
DigitalIOState[] states
