# A steering-wheel angle from whoever steers: the human's wheel (can_bridge) or the
# virtual driver. Both publish this type on steer_cmd, so they are interchangeable.
uint8 SOURCE_HUMAN = 0
uint8 SOURCE_VIRTUAL = 1

std_msgs/Header header                 # stamp: time the angle was measured / computed
uint8 source                           # SOURCE_HUMAN or SOURCE_VIRTUAL
float64 steer_wheel_angle_rad          # delta, positive turns left
float64 steer_wheel_rate_radps         # d delta / dt
bool stale                             # the source lost its input (e.g. silent CAN bus)
