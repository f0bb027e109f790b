# A pilot session anyone can drive on a laptop: the display window's mouse steers (pointer x
# over the window width -> wheel angle, +-90 deg at the edges), no CAN wheel needed. Three
# short fixed-speed tracks in real time (about 20 s each) on gentle random roads; the speed
# tone and the lane buzzer play if there is a sound device.
#   driver-sim experiment run params/experiments/pilot_desk.yaml
# Esc or closing the window aborts the session: the bags so far are kept (the aborted trial
# marked aborted) and the command exits with status 3. Without a screen, run it with
# display: offscreen (nothing to steer with then) or see test/nodes/test_display_session.py.
session: pilot_desk
description: desk-mode pilot, three short tracks, real time
subject: pilot
steering: human
clock_mode: realtime
display: window
input: desk
audio: on
vehicle: params/vehicle.yaml
warmup_s: 3.0
road: {kind: random, length_m: 300.0, cutoff_cycles_per_m: 0.1, psd_magnitude: 5.0e-5, psd_exponent: -2.0}
trials:
  - {track: 1, speed_mps: 15.0, width_m: 3.5, road: {seed: 2101}}
  - {track: 2, speed_mps: 15.0, width_m: 3.0, road: {seed: 2102}}
  - {track: 3, speed_mps: 20.0, width_m: 3.0, road: {seed: 2103}}
