# Chase truth (the report's STATE(14)): primary frame (non-rotating, target-centred), SI units.
# attitude: chase body relative to the primary frame, quaternion x,y,z,w (scalar last).
std_msgs/Header header
uint32 cycle
geometry_msgs/Vector3 position          # m
geometry_msgs/Vector3 velocity          # m/s
geometry_msgs/Vector3 angular_momentum  # N m s, primary frame
geometry_msgs/Quaternion attitude
geometry_msgs/Vector3 angular_rate      # rad/s, chase body axes
float64 mass                            # kg
float64 fuel_used                       # kg
