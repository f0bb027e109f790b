# The chapter-2 speed-choice experiment (Odhams 2006, section 2.1.7): 25 180-degree curves,
# every combination of widths {2.4, 2.8, 3.2, 3.6, 4.2} m and radii {66, 94, 129, 190, 262} m
# in seeded random order, separated by 400 m straights. Free speed (speed_mps: 0): the subject
# uses the pedals ("drive as fast as possible without leaving the track"); the trial ends at
# the end of the road. The neutral-steer vehicle of Table A.6.1.
session: chapter2_speed_choice
description: 25-curve speed choice (section 2.1.7)
subject: ''
steering: human
clock_mode: realtime
vehicle: params/vehicle_table_a61.yaml
warmup_s: 0.0
initial_speed_mps: 20.0
trials:
  - {track: 1, speed_mps: 0.0, width_m: 3.2, road: {kind: chapter2, seed: 2006, straight_m: 400.0}}
