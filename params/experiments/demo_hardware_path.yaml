# The full hardware path without hardware: the typical virtual driver (Table 5.4) steers
# an emulated wheel by hand; the wheel talks CAN (params/can/sim_wheel.dbc) on python-can's
# virtual bus to can_bridge, which feeds the vehicle exactly as a human's wheel would:
#   virtual_driver -(hand_target)-> wheel_emulator -CAN-> can_bridge -(steer_cmd)-> vehicle
#   vehicle -(torque_demand)-> can_bridge -CAN-> wheel_emulator (force feedback, K_col)
# Real time, one short track. For a real rig, drop emulator: and set interface/channel.
session: demo_hardware_path
description: virtual driver's hands on an emulated CAN wheel, real time, one short track
subject: virtual-typical-hands
steering: human
clock_mode: realtime
display: none              # nobody watches: no driver_display (input: can, the CAN path)
audio: none
driver: params/drivers/typical.yaml
vehicle: params/vehicle.yaml
warmup_s: 2.0
road: {kind: random, length_m: 300.0, cutoff_cycles_per_m: 0.1, psd_magnitude: 5.0e-5, psd_exponent: -2.0}
can:
  mapping_file: params/can/sim_wheel.yaml
  interface: virtual
  channel: driver_sim
  emulator: true
  hand: track
trials:
  - {track: 1, speed_mps: 20.0, width_m: 3.5, road: {seed: 101}}
