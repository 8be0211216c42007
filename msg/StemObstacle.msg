# A stem or peduncle in the world model's map: a hard obstacle, the segment start-end with a radius.
uint32 id
geometry_msgs/Point start      # m
geometry_msgs/Point end        # m
float64 radius                 # m
