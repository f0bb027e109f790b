# Speed choice for a virtual driver in free-speed trials (speed_mps: 0), e.g. the chapter-2
# 25-curve session. The curve speed is the least-squares surface of the thesis's subject,
# eq. 2.3 with Table 2.1 (U_cc = a4 + b4/R + c4 W + d4 W/R), approached with planned braking
# and held by pedals that invert eq. B.1 (driver_sim/core/speed_control.py). The steering
# weights are scheduled on speed through Table 5.4's typical driver (G_I: {0.140, 19.4} at
# 20 m/s, {0.0809, 16.8} at 40 m/s), log-linear in speed: the 20 m/s weights alone lose
# stability above about 48 m/s with the 0.2 s delay.
virtual_driver:
  ros__parameters:
    speed_choice:
      enabled: true
      a4_mps: 32.3              # Table 2.1: 3.23 x 10 m/s
      b4_m2ps: -2750.0          # -2.75 x 10^3 m^2/s
      c4_1ps: 8.45              # 1/s
      d4_mps: 255.0             # 2.55 x 10^2 m/s
      max_speed_mps: 60.0       # cap on straights (top speed ~63 m/s, Appendix B)
      decel_mps2: 3.0           # planned braking before a curve
      lookahead_s: 1.0          # the target is read this far ahead
      time_constant_s: 1.0      # speed loop
      gain_speed_step_mps: 1.0  # steering gains designed per 1 m/s band
      weight_speeds_mps: [20.0, 40.0]
      weight_q_y: [0.140, 0.0809]
      weight_q_theta: [19.4, 16.8]
