# Odhams (2006) Table 5.1, session 3: subject 3, 2.5 m lane, 15 tracks of
# 4 km at fixed speeds rising through the session (three tracks per speed), random roads
# with chi_cut = 0.1 cycles/m, kappa = 5e-5, gamma = -2 (Table 5.1 caption); the first
# 10 s of each track are warm-up (section 5.1.2). Track 16 is the free-speed track that
# ended each session (section 5.1.2): the same width, speed on the pedals, "go as fast as
# you can without leaving road, then keep constant speed". A human drives it in real time;
# run the 15 fixed-speed tracks accelerated with a virtual driver with --steering virtual
# --clock accelerated --trials 15 (track 16 too with --speed-choice
# params/drivers/speed_choice_table_2_1.yaml).
session: table5_1_session_03
description: Table 5.1 session 3
subject: '3'
steering: human
clock_mode: realtime
driver: params/drivers/typical.yaml
vehicle: params/vehicle.yaml
warmup_s: 10.0
road: {kind: random, length_m: 4000.0, cutoff_cycles_per_m: 0.1, psd_magnitude: 5.0e-5, psd_exponent: -2.0}
trials:
  - {track: 1, speed_mps: 20.0, width_m: 2.5, road: {seed: 3001}}
  - {track: 2, speed_mps: 20.0, width_m: 2.5, road: {seed: 3002}}
  - {track: 3, speed_mps: 20.0, width_m: 2.5, road: {seed: 3003}}
  - {track: 4, speed_mps: 25.0, width_m: 2.5, road: {seed: 3004}}
  - {track: 5, speed_mps: 25.0, width_m: 2.5, road: {seed: 3005}}
  - {track: 6, speed_mps: 25.0, width_m: 2.5, road: {seed: 3006}}
  - {track: 7, speed_mps: 30.0, width_m: 2.5, road: {seed: 3007}}
  - {track: 8, speed_mps: 30.0, width_m: 2.5, road: {seed: 3008}}
  - {track: 9, speed_mps: 30.0, width_m: 2.5, road: {seed: 3009}}
  - {track: 10, speed_mps: 35.0, width_m: 2.5, road: {seed: 3010}}
  - {track: 11, speed_mps: 35.0, width_m: 2.5, road: {seed: 3011}}
  - {track: 12, speed_mps: 35.0, width_m: 2.5, road: {seed: 3012}}
  - {track: 13, speed_mps: 40.0, width_m: 2.5, road: {seed: 3013}}
  - {track: 14, speed_mps: 40.0, width_m: 2.5, road: {seed: 3014}}
  - {track: 15, speed_mps: 40.0, width_m: 2.5, road: {seed: 3015}}
  - {track: 16, speed_mps: 0.0, width_m: 2.5, road: {seed: 3016}}
