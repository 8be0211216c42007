"""The world model of a plant, ROS-free: fruit hypotheses and stems in ``base``, kept across visits.

* :mod:`~eyeinhand.world.model`: the records (FruitHypothesis, Stem, Detection, View) and WorldModel,
  which fuses the fruit detections of many views (triangulation, association, merging, dropping);
* :mod:`~eyeinhand.world.store`: the SQLite map file, one per robot, keyed by plant, versioned;
* :mod:`~eyeinhand.world.cli`: ``eyeinhand map show|clear PLANT``;
* :mod:`~eyeinhand.world.score`: a map scored against a scene's ground truth (score_map: error per fruit, mm,
  median and p90, missed fruits, false ones).

The ROS node is ``eyeinhand.ros.world_model``; the settings are config/world_model.yaml.
"""
