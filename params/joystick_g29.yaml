# Logitech G29 racing wheel through SDL (driver_sim.display.joystick; input: joystick).
# Axis numbers as SDL reports them on Linux (hid-logitech driver, wheel in 900-degree mode);
# check yours with `python -m driver_sim.display.joystick` (lists joysticks and axes).
# A role's value: raw_at_zero -> 0, raw_at_full -> full_value, linear; within deadzone
# of raw_at_zero -> 0. Steer: wheel angle delta [rad], positive left; pedals: ratio 0..1.
device: G29                     # part of the SDL joystick name, any case; '' : the first
steer:                          # SDL -1 (full left) .. +1 (full right), 900 deg lock to lock
  axis: 0
  raw_at_zero: 0.0
  raw_at_full: 1.0
  full_value: -7.853981633974483  # -450 deg at full right (+450 deg at full left)
  deadzone: 0.0
throttle:                       # +1 released, -1 floored
  axis: 2
  raw_at_zero: 1.0
  raw_at_full: -1.0
  full_value: 1.0
  deadzone: 0.02
brake:
  axis: 3
  raw_at_zero: 1.0
  raw_at_full: -1.0
  full_value: 1.0
  deadzone: 0.02
