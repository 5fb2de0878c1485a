# Image interpretation (ATITUD + MPROVE) at the measurement epoch (header.stamp, the 4th flash).
# chase_position in the primary frame; target_attitude relative to the primary frame (x,y,z,w).
# aid: which docking aid was commanded to flash and measured (avrd_common/aids.py; 0 = the docking-face aid).
# position_covariance: eq [30]-[33], row-major 3x3, primary frame. attitude_covariance: eq [19]-[20], row-major 4x4.
std_msgs/Header header
uint32 cycle
bool valid
string reason
geometry_msgs/Vector3 chase_position
float64[9] position_covariance
geometry_msgs/Quaternion target_attitude
float64[16] attitude_covariance
ImuSample imu
string lens
uint8 aid
