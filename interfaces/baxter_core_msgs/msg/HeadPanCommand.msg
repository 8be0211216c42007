# Turn the head.
float32 target        # pan angle, rad
float32 speed_ratio   # fraction of maximum speed in [MIN_SPEED_RATIO, MAX_SPEED_RATIO]
float32 MAX_SPEED_RATIO = 1.0
float32 MIN_SPEED_RATIO = 0.0
uint8 enable_pan_request   # override of the automatic pan enable
uint8 REQUEST_PAN_DISABLE = 0
uint8 REQUEST_PAN_ENABLE = 1
uint8 REQUEST_PAN_VOID = 2
