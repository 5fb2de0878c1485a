# State of the run, published by the sim every cycle and once more at the end.
std_msgs/Header header
uint32 cycle
string state               # "running" | "finished" | "aborted"
string outcome             # "", "docked", "crashed", "fuel_exhausted", "time_limit", "aborted"
float64 sim_time           # s
float64 fuel_used          # kg
float64 misalignment_deg
float64 closing_speed      # m/s
float64 lateral_miss       # m
float64 range              # m, between the docking fixture tips
string detail              # e.g. the node that stopped answering
