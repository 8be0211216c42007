# Several endpoints, names[i] belongs to states[i].
string[] names
EndpointState[] states
