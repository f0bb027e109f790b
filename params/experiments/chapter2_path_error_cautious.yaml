# Risk strategy (section 2.3): chapter2_path_error.yaml with a cautious driver, half the
# weight on travel time (params/drivers/speed_choice_path_error_cautious.yaml).
session: chapter2_path_error_cautious
description: 25-curve speed choice, cautious path-error driver (W3 = 80 m/s)
subject: virtual-typical
steering: virtual
clock_mode: accelerated
driver: params/drivers/typical.yaml
speed_choice: params/drivers/speed_choice_path_error_cautious.yaml
vehicle: params/vehicle.yaml
warmup_s: 0.0
initial_speed_mps: 20.0
trials:
  - {track: 1, speed_mps: 0.0, width_m: 3.2, road: {kind: chapter2, seed: 2006, straight_m: 400.0}}
