"""Active perception (issue 15), ROS-free: the occupancy grid of the canopy (:mod:`~eyeinhand.viewplan.grid`) and
the view planners on it (:mod:`~eyeinhand.viewplan.planner`); the harvest states using them are in
:mod:`eyeinhand.harvest.views`."""
