# Online lateral error in intrinsic coordinates (Appendix D) and the lane buzzer.
std_msgs/Header header                 # stamp: that of the vehicle state it belongs to
float64 s_m                            # distance along the road of the perpendicular foot
float64 lateral_error_m                # positive when the vehicle is left of the spine
float64 heading_error_rad              # vehicle yaw minus road heading
float64 lane_width_m                   # W here
float64 lane_margin_m                  # (W - W_v) / 2
bool lane_departure                    # buzzer on: |lateral_error_m| > lane_margin_m
float64 p95_lateral_error_m            # running 95th percentile of |e| this trial (after warm-up)
float64 p95_heading_error_rad          # running 95th percentile of |heading error|
float64 buzzer_time_s                  # time spent out of lane this trial (after warm-up)
bool warmup                            # true during the trial's warm-up period
