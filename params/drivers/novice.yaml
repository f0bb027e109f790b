# The thesis's novice driver: model G_II fitted to subject 1 (no road experience) on the
# 2.5 m road at 20 m/s (Odhams 2006, Table 5.4: q_y = 0.0546, q_theta = 8.48,
# Xi(upsilon) = 7.63 deg), delay 0.2 s (Table 5.3).
virtual_driver:
  ros__parameters:
    model: G_II
    q_y: 0.0546
    q_theta: 8.48
    preview_time_s: 4.0
    sample_period_s: 0.05
    loop_delay_s: 0.2
    noise_rms_rad: 0.13317         # 7.63 deg
    noise_colour: M
    seed: 1
