# The thesis's typical experienced driver: model G_I fitted to subjects 2-5 on the 2.5 m
# road at 20 m/s (Odhams 2006, Table 5.4: q_y = 0.140, q_theta = 19.4, Xi(upsilon) = 7.24 deg)
# with the delay chosen for G_I (Table 5.3: 0.2 s). The noise RMS is that Xi(upsilon), coloured
# by M (section 4.2.1.2: the noise colour observed from drivers).
virtual_driver:
  ros__parameters:
    model: G_I
    q_y: 0.14                 # [1/m^2]
    q_theta: 19.4             # [1/rad^2]
    preview_time_s: 4.0
    sample_period_s: 0.05
    loop_delay_s: 0.2
    noise_rms_rad: 0.12636         # 7.24 deg
    noise_colour: M
    seed: 1
