# Several assemblies, names[i] belongs to states[i].
string[] names
AssemblyState[] states
