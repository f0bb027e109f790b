# A road in intrinsic coordinates (README "Road file format"). Published latched.
std_msgs/Header header                 # frame_id: map
uint32 trial_index                     # the trial this road belongs to
string name                            # random_psd, curve_180, chapter2_experiment, ...
float64 x0_m                           # ground position of the first node
float64 y0_m
float64[] s_m                          # distance along the spine of each node, increasing
float64[] heading_rad                  # spine heading at each node (linear in s between)
float64[] width_m                      # lane width of the segment starting at each node
float64 vehicle_width_m                # W_v: the lane is left when |e| > (W - W_v) / 2
string metadata_json                   # generator, seed, parameters
