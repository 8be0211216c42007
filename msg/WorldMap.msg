# The world model's map of one plant.
Header header                  # stamp of the latest update, frame_id = the map's frame (base)
string plant_id
FruitHypothesis[] fruits
StemObstacle[] stems
