# Pedal positions from the CAN bridge (or a script). The vehicle uses
# phi = throttle_ratio - brake_ratio (Appendix B).
std_msgs/Header header
float64 throttle_ratio                 # 0 (released) .. 1 (floored)
float64 brake_ratio                    # 0 .. 1
bool stale                             # no pedal frames for longer than the timeout
