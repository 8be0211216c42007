# Attach a URDF fragment to the robot description at run time (empty urdf removes it).
time time       # creation time, also used as a sequence number
string link     # parent link
string joint    # joint to configure
string urdf     # the fragment, XML or JSON
