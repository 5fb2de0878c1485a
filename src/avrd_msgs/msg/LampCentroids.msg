# The four lamp centroids of one cycle (flash order 2, 1, 3, 2); invalid lamps are marked, never guessed.
std_msgs/Header header
uint32 cycle
string lens
LampCentroid[4] flashes
