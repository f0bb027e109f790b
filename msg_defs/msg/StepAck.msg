# Accelerated (lock-step) mode: a node reports it has processed everything up to tick.
std_msgs/Header header
string node_name
uint64 tick
