# The SLAM pose graph, in LSD-SLAM's keyframeGraphMsg layout (little-endian packed records).
uint32 numFrames         # number of keyframes
uint8[] frameData        # numFrames records: int32 id, float32[7] camToWorld
uint32 numConstraints    # number of constraints
uint8[] constraintsData  # numConstraints records: int32 from, int32 to, float32 err
