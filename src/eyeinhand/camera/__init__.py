"""Camera model, rectification, colour gains and calibration (paper sections 2.1.2 and 3.3.2)."""
