# The chapter-2 speed-choice experiment (Odhams 2006, section 2.1.7) driven by a virtual
# driver, to check a set-up before subjects drive it (chapter2_speed_choice.yaml): the same
# 25 curves, free speed (speed_mps: 0) in accelerated lock-step time. The typical driver
# (Table 5.4) steers; it chooses its speed with the Table 2.1 surface (eq. 2.3) and its
# steering weights follow Table 5.4 with speed (params/drivers/speed_choice_table_2_1.yaml).
# `driver-sim speed-choice` then fits the chapter-2 models to the bag. On this neutral-steer
# vehicle (Table A.6.1) the typical driver's steering (G_I, 0.2 s delay) is stable only up to
# 38 m/s, so the driver caps its speed there: the faster curves of Table 2.1 are driven at
# 38 m/s (README, "Speed choice").
session: chapter2_speed_choice_virtual
description: 25-curve speed choice (section 2.1.7), virtual driver
subject: virtual-typical
steering: virtual
clock_mode: accelerated
driver: params/drivers/typical.yaml
speed_choice: params/drivers/speed_choice_table_2_1.yaml
vehicle: params/vehicle_table_a61.yaml
warmup_s: 0.0
initial_speed_mps: 20.0
trials:
  - {track: 1, speed_mps: 0.0, width_m: 3.2, road: {kind: chapter2, seed: 2006, straight_m: 400.0}}
