# Guidance output for one cycle. header.stamp = time the command takes effect (the thruster command change).
# durations[j]: seconds thruster j+1 fires from header.stamp (0 = off). The sim and the position filter both use it.
std_msgs/Header header
uint32 cycle
bool[14] on
float64[14] durations
string lens               # lens for the next flashes: "long" | "short"
string mode
string hold_reason        # non-empty when guidance holds (no thrust) because its inputs are unusable
