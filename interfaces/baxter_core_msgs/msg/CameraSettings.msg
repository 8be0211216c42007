# Settings used when opening a camera.
int32 width              # px
int32 height             # px
float32 fps              # frames per second
CameraControl[] controls # extra settings (exposure, gain, ...)
