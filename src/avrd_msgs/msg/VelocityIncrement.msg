# Precision accelerometers (issue 13 §3): the measured specific force (thrust only) integrated over
# [interval_start, header.stamp], the previous measurement epoch to this one (cycle `cycle`).
# delta_v = integral of a dt (m/s); delta_p = integral of (t - s) a(s) ds (m), its effect on position at the stamp;
# both primary frame. covariance: 6x6 of (delta_p, delta_v), row-major, as the sensor states it.
# valid = false (cycle 0: no interval yet): no measurement.
std_msgs/Header header
uint32 cycle
bool valid
builtin_interfaces/Time interval_start
geometry_msgs/Vector3 delta_p
geometry_msgs/Vector3 delta_v
float64[36] covariance
