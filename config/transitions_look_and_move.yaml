# Look-and-move (the baseline the paper argues against): config/transitions.yaml with ScanPlant's
# `fruit found` routed to LookAndMove (one sensing step, one open-loop move) instead of VisualServo.
# Only this table differs; select it with transitions_file (launch arg `transitions`, or
# `eyeinhand harvest --strategy look-and-move`).
# The application state machine (paper section 2.1.1, Fig. 7), in the shape of the 2015 code's
# application_control/transitions/transitions.yaml: a start_state, then one entry per state with its
# label, a description and outcome -> next state. Re-route the cycle here, without touching code.
# Validated at start-up: an unknown state or outcome, an outcome without a transition and a state
# that cannot be reached from start_state are each named in the error.
# `outcomes` (not in the 2015 file) lists the machine's own terminal outcomes.
- start_state: ColdBoot
- outcomes: [shutdown]
- state:
    state_label: ColdBoot
    descriptive_name: Waits for every required node, topic and service, with timeouts.
    transitions:
      ready: Ready
      not ready: Error
      preempted: Ready
      error: Error
- state:
    state_label: Ready
    descriptive_name: All systems are ready; waits for a start request.
    transitions:
      start: MoveToHome
      shutdown: shutdown
      error: Error
- state:
    state_label: MoveToHome
    descriptive_name: Moves the end effector to the home pose 0.40 m in front of the plant.
    transitions:
      goal reached: ScanPlant
      goal not reached: Error
      preempted: Ready
      error: Error
- state:
    state_label: ScanPlant
    descriptive_name: Moves along the scan waypoints, detecting fruit at 20 Hz; keeps the pose with the largest fruit area.
    transitions:
      fruit found: LookAndMove
      no fruit: Ready
      goal not reached: Error
      preempted: Ready
      error: Error
- state:
    state_label: LookAndMove
    descriptive_name: Moves to the best scan pose, senses the fruit once, then moves open loop to the stand-off in front of it.
    transitions:
      goal reached: Ready
      fruit lost: Error
      goal not reached: Error
      preempted: Ready
      error: Error
- state:
    state_label: Error
    descriptive_name: Logs the cause, stops the arm and returns to Ready.
    transitions:
      recovered: Ready
