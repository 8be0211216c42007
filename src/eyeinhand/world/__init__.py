"""The world model of a plant, ROS-free: fruit hypotheses and stems in ``base``, kept across visits.

* :mod:`~eyeinhand.world.model`: the records (FruitHypothesis, Stem, Detection, View) and WorldModel,
  which fuses the fruit detections of many views (triangulation, association, merging, dropping);
* :mod:`~eyeinhand.world.store`: the SQLite map file, one per robot, keyed by plant, versioned;
* :mod:`~eyeinhand.world.cli`: ``eyeinhand map show|clear PLANT``.

The ROS node is ``eyeinhand.ros.world_model``; the settings are config/world_model.yaml.
"""
