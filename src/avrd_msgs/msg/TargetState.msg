# Target (LDEF) truth: attitude relative to the primary frame (x,y,z,w) and angular momentum (primary frame).
std_msgs/Header header
uint32 cycle
geometry_msgs/Quaternion attitude
geometry_msgs/Vector3 angular_momentum  # N m s, primary frame (constant when torque-free)
geometry_msgs/Vector3 angular_rate      # rad/s, target body axes
