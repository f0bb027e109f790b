# The path-error driver of speed_choice_path_error.yaml with half the weight on travel time
# (W3 = 80 m/s instead of 160): a cautious risk strategy (section 2.3).
virtual_driver:
  ros__parameters:
    speed_choice:
      enabled: true
      model: path_error
      strategy: cost              # or variable_risk: fastest speed whose rho fits the lane
      w_path_error: 1.0           # W1 (held: J's scale is not identifiable)
      w_lateral_accel: 0.07       # W2 [s^2/m]
      w_time: 80.0               # W3 [m/s]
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
