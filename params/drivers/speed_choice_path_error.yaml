# Speed choice from the driver's own predicted path error (Odhams 2006, section 2.3,
# Figure 2.16; driver_sim/core/path_error_speed.py), for free-speed trials (speed_mps: 0).
# On approach to each curve the driver predicts rho_95(|y_p0|) at every stable speed from its
# experience (a prior corrected after every curve by the error it achieved, older curves
# fading by forgetting_factor), and picks the speed minimising
#   J = W1 rho_95 / ((W - W_v)/2) + W2 U^2 |kappa| + W3 / U.
# W2 and W3 were fitted (core.path_error_speed.fit_choice_weights, W1 held at 1) to the
# thesis subject's Table 2.1 curve speeds with the typical driver of Table 5.4 steering:
# RMS speed error 4.8 m/s over the 25 curves (the thesis's own path-error model: 6.10 m/s
# SD, Table 2.10). The pedals, braking and stability cap are those of the regression
# driver (speed_choice_table_2_1.yaml); straights are driven at the cap.
virtual_driver:
  ros__parameters:
    speed_choice:
      enabled: true
      model: path_error
      strategy: cost              # or variable_risk: fastest speed whose rho fits the lane
      w_path_error: 1.0           # W1 (held: J's scale is not identifiable)
      w_lateral_accel: 0.07       # W2 [s^2/m]
      w_time: 160.0               # W3 [m/s]
      risk_percentile: 95.0       # lambda of rho_lambda(|y_p0|)
      prior: analytic             # the driver's analytic prediction x prior_scale
      prior_scale: 1.0
      prior_curves: 10.0          # the prior weighs as much as 10 curves of experience
      forgetting_factor: 0.95
      min_speed_mps: 5.0
      experience_file: ''         # '' : experience kept only within one run
      max_speed_mps: 60.0
      decel_mps2: 3.0
      lookahead_s: 1.0
      time_constant_s: 1.0
      gain_speed_step_mps: 1.0
      weight_speeds_mps: [20.0, 40.0]   # Table 5.4's typical driver, log-linear in speed
      weight_q_y: [0.140, 0.0809]
      weight_q_theta: [19.4, 16.8]
