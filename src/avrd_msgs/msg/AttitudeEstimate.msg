# Target-attitude filter output (INCRPA/PRPESA): quaternion x,y,z,w and angular momentum (primary frame).
std_msgs/Header header
uint32 cycle
float64[7] state          # q1 q2 q3 q4, L1 L2 L3 (N m s)
float64[49] covariance    # row-major 7x7
bool measurement_used
uint32 rejected_total
float64 nis
bool valid
string reason
bool recovered            # this cycle re-initialised the filter after consistent rejections
uint32 recoveries_total
