# Chase IMU output: measured attitude relative to the primary frame and body rates.
builtin_interfaces/Time stamp
geometry_msgs/Quaternion attitude
geometry_msgs/Vector3 angular_rate      # rad/s, chase body axes
