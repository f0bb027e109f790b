# One presented frame of the driver display (driver_display, every frame).
# The display delay of section 2.1.2 (~20 ms in the thesis) is state_age_s.
std_msgs/Header header                 # stamp: when the frame was presented (node clock)
uint32 trial_index                     # trial of the vehicle state shown
uint64 frame                           # frame counter; its low 16 bits are the frame tag
float64 state_stamp_s                  # header stamp [s] of the vehicle state the frame shows
uint64 state_tick                      # that state's tick
float64 state_age_s                    # presentation time - state_stamp
float64 extrapolation_s                # how far the camera was extrapolated past the state
float64 frame_interval_s               # since the previous presented frame (0: the first)
float64 render_s                       # time spent drawing and presenting this frame
