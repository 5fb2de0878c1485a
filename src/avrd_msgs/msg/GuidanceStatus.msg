# What guidance decided this cycle and why (for plots and post-mortems).
std_msgs/Header header
uint32 cycle
string mode
geometry_msgs/Vector3 goal           # translational goal, primary frame
float64 range_estimate               # m
float64[3] attitude_error            # yaw, pitch, roll (rad), eq [40]-[42]
float64 safety_margin                # m (2 sigma beyond 12 m)
float64 misalignment_allowance       # m (0 to 19.5 m)
float64 anticipation_time            # s
string hold_reason
string detail                        # JSON with anything else the guidance wants to say
