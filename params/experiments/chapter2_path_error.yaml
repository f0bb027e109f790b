# The chapter-2 speed-choice experiment (section 2.1.7, the 25 curves of
# chapter2_speed_choice.yaml) driven by the path-error speed-choice driver of section 2.3:
# the typical driver (Table 5.4) steers and picks each curve's speed minimising
# J = W1 rho95/tol + W2 Gamma + W3/U from its experience of its own path error
# (params/drivers/speed_choice_path_error.yaml; docs/path_error_speed_choice.md). The
# vehicle is Table A.6.2's (on the neutral-steer A.6.1 the typical driver is stable only to
# 38 m/s). Analyse with: driver-sim speed-choice out/chapter2_path_error
session: chapter2_path_error
description: 25-curve speed choice (section 2.1.7), path-error driver (section 2.3)
subject: virtual-typical
steering: virtual
clock_mode: accelerated
driver: params/drivers/typical.yaml
speed_choice: params/drivers/speed_choice_path_error.yaml
vehicle: params/vehicle.yaml
warmup_s: 0.0
initial_speed_mps: 20.0
trials:
  - {track: 1, speed_mps: 0.0, width_m: 3.2, road: {kind: chapter2, seed: 2006, straight_m: 400.0}}
