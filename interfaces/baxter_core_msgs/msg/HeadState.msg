# State of the head.
float32 pan        # rad
bool isTurning
bool isNodding
bool isPanEnabled
