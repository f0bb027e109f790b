# State of the simulated vehicle after one integration step (vehicle_dynamics, 500 Hz).
# Frames and signs: README "Conventions" (ISO 8855, y and yaw positive to the left).
std_msgs/Header header                 # stamp: simulation time of this state; frame_id: map
uint32 trial_index                     # which trial of the session (0 when run standalone)
uint64 tick                            # integration steps since the trial started
float64 x_m                            # centre of mass, ground frame
float64 y_m
float64 yaw_rad                        # theta, unwrapped
float64 lateral_velocity_mps           # v (nu), vehicle frame
float64 yaw_rate_radps                 # omega
float64 speed_mps                      # U
float64 longitudinal_accel_mps2        # dU/dt (Appendix B)
float64 steer_wheel_angle_rad          # steering-wheel angle applied over the last step
float64 throttle                       # phi in [-1, 1] applied over the last step (< 0 brakes)
bool steer_input_stale                 # no steering input for longer than the timeout: held
bool trial_done                        # last state of the trial (duration reached)
