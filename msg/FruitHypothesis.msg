# One fruit of the world model's map (eyeinhand.world.model.FruitHypothesis), in the map's frame.
uint32 id
geometry_msgs/Point position   # centre, m
float64[9] covariance          # of the position, row-major, m^2
float64 radius                 # m
string ripeness                # ripeness class of the latest detection
uint32 times_seen              # detections associated with it
geometry_msgs/Point[] views    # camera positions it was seen from, m
string status                  # seen, attempted, harvested, failed or unreachable
string reason                  # why it failed (status failed), else empty
bool confirmed                 # the map's evidence makes it a fruit (eyeinhand.world.model.WorldModel.confirms)
time last_update               # stamp of its latest detection or status change
