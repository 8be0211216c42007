"""Image-based visual servoing (paper sections 2.1.4 and 3.3.4), free of ROS.

``ibvs`` holds the maths shared by both backends (interaction matrix of eq. 7, gains, validation,
saturation), ``backends`` the two implementations of the control law v = -lambda L^+ (s - s*) of
eq. (1) (ViSP through the compiled ``eyeinhand._visp`` module, and numpy), ``depth`` the feature
depth estimate, ``closed_loop`` a pinhole-camera simulation of the loop, ``check`` the
``eyeinhand servo-check`` command.
"""
