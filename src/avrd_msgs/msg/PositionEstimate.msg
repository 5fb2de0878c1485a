# Position filter output (INCORP/PROPES): chase position and velocity, primary frame, at header.stamp.
std_msgs/Header header
uint32 cycle
float64[6] state          # x, y, z (m), vx, vy, vz (m/s)
float64[36] covariance    # row-major 6x6
bool measurement_used
uint32 rejected_total     # measurements refused so far (gate or bad input)
float64 nis               # normalised innovation squared of this update (NaN if none)
bool valid
string reason
bool recovered            # this cycle re-initialised the filter after consistent rejections
uint32 recoveries_total
