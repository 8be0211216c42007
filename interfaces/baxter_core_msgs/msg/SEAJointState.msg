# Series-elastic actuator detail for every joint of a limb; arrays are indexed like name.
Header header
string[] name
float64[] commanded_position      # rad
float64[] commanded_velocity      # rad/s
float64[] commanded_acceleration  # rad/s^2
float64[] commanded_effort        # Nm
float64[] actual_position         # rad
float64[] actual_velocity         # rad/s
float64[] actual_effort           # Nm
float64[] gravity_model_effort    # Nm
float64[] gravity_only            # Nm
float64[] hysteresis_model_effort # Nm
float64[] crosstalk_model_effort  # Nm
float64 hystState
