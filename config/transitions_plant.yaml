# The whole-plant session (issue 14; states in src/eyeinhand/harvest/plant_session.py): map the plant,
# then harvest every ripe fruit the arm reaches, one after another, until none is left or the time
# budget (config/plant_session.yaml) is spent. The one-fruit cycle stays config/transitions.yaml.
# Select it with transitions_file (launch arg `transitions`); `eyeinhand harvest-plant` does.
- start_state: ColdBoot
- outcomes: [shutdown]
- state:
    state_label: ColdBoot
    descriptive_name: Waits for every required node, topic and service (the world model's and the harvest action's too), with timeouts.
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
      goal reached: MapPlant
      goal not reached: Error
      preempted: Ready
      error: Error
- state:
    state_label: MapPlant
    descriptive_name: Scans the plant while the world model maps every fruit (fewer waypoints on a revisit or when looking again).
    transitions:
      mapped: SelectFruit
      no ripe fruit: Ready
      goal not reached: Error
      preempted: Ready
      error: Error
- state:
    state_label: SelectFruit
    descriptive_name: Picks the ripe fruit with the cheapest clear approach the arm reaches; when none is left, looks again if a fruit came off since the last scan, else ends the session.
    transitions:
      fruit chosen: ApproachFruit
      look again: MapPlant
      none left: Ready
      budget spent: Ready
      preempted: Ready
      error: Error
- state:
    state_label: ApproachFruit
    descriptive_name: Visual servo to the chosen fruit, on its own features, until centred at the stand-off.
    transitions:
      goal reached: HarvestFruit
      fruit lost: MarkFailed
      goal not reached: MarkFailed
      preempted: Ready
      error: Error
- state:
    state_label: HarvestFruit
    descriptive_name: Performs the harvest action and records the outcome in the map.
    transitions:
      harvested: Retreat
      missed: Retreat
      preempted: Ready
      error: Error
- state:
    state_label: MarkFailed
    descriptive_name: Records in the map why the approach failed.
    transitions:
      marked: Retreat
      preempted: Ready
      error: Error
- state:
    state_label: Retreat
    descriptive_name: Backs the camera out along the approach line.
    transitions:
      clear: SelectFruit
      goal not reached: Error
      preempted: Ready
      error: Error
- state:
    state_label: Error
    descriptive_name: Logs the cause, stops the arm and returns to Ready.
    transitions:
      recovered: Ready
