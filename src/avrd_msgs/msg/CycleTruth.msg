# Published by the sim at the start of each decision cycle: the four flashes, the IMU at the 4th flash
# (the measurement epoch) and the lens in use. header.stamp = first flash time (sim time).
std_msgs/Header header
uint32 cycle
FlashTruth[4] flashes
ImuSample imu
string lens        # "long" | "short"
