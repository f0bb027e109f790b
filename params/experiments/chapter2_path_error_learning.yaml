# Learning (section 2.3, Figure 2.18): the 25 curves of chapter2_path_error.yaml driven four
# times in a row (trial k = session k of the same course) by a driver whose prior expects
# twice the path error it makes. Its experience carries from trial to trial (and to a
# later run through speed_choice.experience_file, if set); the speed per curve against the
# trial number shows it converging (docs/path_error_speed_choice.md).
session: chapter2_path_error_learning
description: the 25 curves four times in a row, a pessimistic path-error driver learns
subject: virtual-typical
steering: virtual
clock_mode: accelerated
driver: params/drivers/typical.yaml
speed_choice: params/drivers/speed_choice_path_error_pessimistic.yaml
vehicle: params/vehicle.yaml
warmup_s: 0.0
initial_speed_mps: 20.0
trials:
  - {track: 1, speed_mps: 0.0, width_m: 3.2, road: {kind: chapter2, seed: 2006, straight_m: 400.0}}
  - {track: 2, speed_mps: 0.0, width_m: 3.2, road: {kind: chapter2, seed: 2006, straight_m: 400.0}}
  - {track: 3, speed_mps: 0.0, width_m: 3.2, road: {kind: chapter2, seed: 2006, straight_m: 400.0}}
  - {track: 4, speed_mps: 0.0, width_m: 3.2, road: {kind: chapter2, seed: 2006, straight_m: 400.0}}
