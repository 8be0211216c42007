"""The ROS layer: node classes and message conversions. The only subpackage that imports rospy."""
import os

# Each node is a small process doing small matrix products, and a harvest run is ten of them on few
# cores. OpenBLAS's worker threads busy-wait (sched_yield) after every call: with its default thread
# count they took ~15 of the ~80 CPU-seconds of a simulated harvest cycle (time(1) of one trial).
# Set before numpy loads.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
