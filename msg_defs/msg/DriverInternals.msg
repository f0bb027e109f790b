# What the virtual driver computed at one sample, to check a run against the truth.
std_msgs/Header header                 # stamp: that of the vehicle state it used
string model                           # G_I ... G_VIII
float64 design_speed_mps               # U the controller was designed for
float64 preview_spacing_m              # U T between preview points
float64 s_p0_m                         # road distance of the point on the vehicle's lateral axis
float64[] preview_offsets_m            # y_p0 .. y_pn in the vehicle frame
float64 lqr_output_rad                 # u before the loop delay
float64 nms_input_rad                  # delta_nms (NMS models), else the delayed output
float64 noise_rad                      # eta
float64 steer_wheel_angle_rad          # what was published on steer_cmd
bool saturated
