"""The harvesting application's states (paper section 3.3.5, Fig. 7), ROS-free.

:mod:`~eyeinhand.harvest.ports` declares what the states need from the outside world (arm, camera
features, servo law, clock); the ROS layer implements it (``eyeinhand.ros.application_control``)
and the unit tests implement it with a kinematic fake. :mod:`~eyeinhand.harvest.base` holds what
every state shares (the HarvestState base, the fruit's depth); :mod:`~eyeinhand.harvest.states` holds
ColdBoot, Ready, MoveToHome, ScanPlant, VisualServo, RecoverView and Error,
:mod:`~eyeinhand.harvest.look_and_move` the open-loop baseline;
:func:`~eyeinhand.harvest.machine.build_machine` wires them by label with config/transitions.yaml.
"""
