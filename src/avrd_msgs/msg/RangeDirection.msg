# RF range/direction aid (issue 13 §2) at the measurement epoch (header.stamp, the 4th flash of cycle `cycle`).
# range: chase centre of mass to the target centre, m. direction: unit line of sight from the chase to the target
# centre, chase body axes. range_sigma (m) and direction_sigma (rad, per axis across the line of sight): the 1-sigma
# the sensor states (range_sigma = a + b*range). valid = false (beyond the aid's range): no measurement, see reason.
std_msgs/Header header
uint32 cycle
bool valid
string reason
float64 range
geometry_msgs/Vector3 direction
float64 range_sigma
float64 direction_sigma
