# The chapter-4 validation driver (Odhams 2006, Tables 4.1 and 4.2): G_I with
# {q_y, q_theta} = {0.05, 5} (the table's columns are swapped in print), coloured noise M at
# Xi(eta) = 10 deg and tau = 0.2 s.
virtual_driver:
  ros__parameters:
    model: G_I
    q_y: 0.05
    q_theta: 5.0
    loop_delay_s: 0.2
    noise_rms_rad: 0.17453292519943295   # 10 deg
    noise_colour: M
    seed: 1
