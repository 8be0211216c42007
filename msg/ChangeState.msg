# Request to force the application state machine into a state.
string state_label     # label of the target state, as in config/transitions.yaml
