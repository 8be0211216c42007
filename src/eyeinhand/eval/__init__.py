"""Evaluation (beyond the paper): scoring harvest cycles from ground truth, live or from a recorded bag.

Only this package and the simulator read ``/sim/ground_truth``; no control node does.
"""
