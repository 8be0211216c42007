# The application control node's current state, published latched on every transition.
Header header          # stamp = time of the transition
string name            # state label, as in config/transitions.yaml (for example "ScanPlant")
string description     # human-readable description of what the state does
