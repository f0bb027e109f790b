# Steering-wheel torque the vehicle wants the wheel motor to apply (force feedback).
std_msgs/Header header
float64 column_torque_nm               # positive turns the wheel left
