"""Semi-dense direct SLAM (ROS-free): our Python implementation of LSD-SLAM's method.

Modules: ``geometry`` (SE3/Sim3, Umeyama), ``frame`` (pyramid, gradients), ``tracker`` (SE3 direct
alignment), ``depthmap`` (line stereo, EKF fusion, regularisation, propagation), ``system`` (the
pipeline: monocular and kinematic modes, keyframe selection), ``messages`` (LSD keyframe/graph
layouts, viewer filter), ``metrics``, ``sequence`` (TUM folders), ``evaluate`` (slam-eval),
``export`` (export-sequence), ``synthetic`` (textured-plane renderer for tests).
"""
