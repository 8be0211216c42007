# Several navigators, names[i] belongs to states[i].
string[] names
NavigatorState[] states
