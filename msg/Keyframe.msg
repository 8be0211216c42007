# A SLAM frame with its semi-dense inverse depth map, in LSD-SLAM's keyframeMsg layout.
int32 id               # frame id
float64 time           # frame timestamp, s
bool isKeyframe        # true for keyframes, false for live frames
float32[7] camToWorld  # Sim3 camera-to-world: qx, qy, qz, qw (norm = scale), tx, ty, tz
float32 fx             # intrinsics of the depth map's resolution, px
float32 fy
float32 cx
float32 cy
uint32 height          # depth map size, px
uint32 width
uint8[] pointcloud     # width*height row-major records of 12 bytes:
                       #   float32 idepth, float32 idepth_var, uint8 color[4]; invalid idepth = -1;
                       #   color[3] = 255, or 254 for pixels the node's publish filter kept (messages.PREFILTERED_ALPHA)
