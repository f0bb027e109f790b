# Raw steering-wheel device state decoded from CAN by can_bridge.
std_msgs/Header header
float64 steer_wheel_angle_rad
float64 steer_wheel_rate_radps
float64 motor_torque_nm                # torque the device reports it applies
uint8 counter                          # rolling frame counter from the device
uint8 status                           # device status byte (see params/can/*.dbc)
bool stale
