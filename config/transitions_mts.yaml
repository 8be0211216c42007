# The 3D-Move-To-See style baseline of issue 15: config/transitions.yaml with ScanPlant's outcomes routed to
# MoveToSee (src/eyeinhand/harvest/views.py, config/views.yaml; no map). `eyeinhand harvest --strategy mts`.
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
      fruit found: MoveToSee
      no fruit: MoveToSee
      goal not reached: Error
      preempted: Ready
      error: Error
- state:
    state_label: MoveToSee
    descriptive_name: 3D-Move-To-See style baseline, gradient ascent of the detected fruit area over the view's azimuth and elevation; hands the best view to VisualServo.
    transitions:
      fruit found: VisualServo
      no view: Error
      no map: Error
      goal not reached: Error
      preempted: Ready
      error: Error
- state:
    state_label: VisualServo
    descriptive_name: Moves to the best scan pose, then servos towards the fruit until centred at the stand-off distance.
    transitions:
      goal reached: Ready
      fruit lost: RecoverView
      goal not reached: Error
      preempted: Ready
      error: Error
# Beyond the paper: the fruit left the view during servoing.
- state:
    state_label: RecoverView
    descriptive_name: Returns to the last pose that saw the fruit; if it is still lost, scans again (bounded retries).
    transitions:
      fruit seen: VisualServo
      still lost: ScanPlant
      retries exhausted: Error
      preempted: Ready
      error: Error
- state:
    state_label: Error
    descriptive_name: Logs the cause, stops the arm and returns to Ready.
    transitions:
      recovered: Ready
