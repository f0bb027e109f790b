# Start and end of a trial, published (latched) by the experiment runner.
std_msgs/Header header
string session                         # e.g. table5_1_session_02
uint32 trial_index                     # 0-based position in the session
string event                           # start | end
float64 speed_mps                      # fixed speed, 0 for free speed choice
float64 warmup_s                       # data before header.stamp + warmup_s is warm-up
string metadata_json                   # subject, track, width, road seed, driver truth, ...
