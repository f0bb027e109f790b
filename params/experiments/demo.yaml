# The demo session: the thesis's typical virtual driver (Table 5.4, G_I {0.140, 19.4},
# tau 0.2 s, 7.24 deg coloured noise) on three 2 km random roads, accelerated lock-step;
# The driver is identified online as it drives (driver_identifier: G_I every 10 s after the
# warm-up; each bag keeps the estimates); `make demo` then identifies G_I from each bag
# offline and re-drives each identified driver over its recording (driver-sim rerun).
session: demo
description: three short random tracks driven by the typical virtual driver
subject: virtual-typical
steering: virtual
clock_mode: accelerated
driver: params/drivers/typical.yaml
vehicle: params/vehicle.yaml
warmup_s: 10.0
online_identification: {models: [G_I], update_period_s: 10.0}
road: {kind: random, length_m: 2000.0, cutoff_cycles_per_m: 0.1, psd_magnitude: 5.0e-5, psd_exponent: -2.0}
trials:
  - {track: 1, speed_mps: 20.0, width_m: 3.5, road: {seed: 101}}
  - {track: 2, speed_mps: 25.0, width_m: 3.5, road: {seed: 102}}
  - {track: 3, speed_mps: 30.0, width_m: 3.5, road: {seed: 103}}
