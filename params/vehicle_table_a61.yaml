# Vehicle of the chapter-2 180-degree curve tests (Table A.6.1, neutral steer) with the longitudinal model of
# Appendix B. SI units, unit in each key; every key is required. Read by the nodes
# (--ros-args --params-file) and by the offline tools (--vehicle params/vehicle.yaml).
/**:
  ros__parameters:
    cornering_stiffness_front_npr: 152386.0   # C_f [N/rad]
    cornering_stiffness_rear_npr: 152386.0    # C_r [N/rad]
    cg_to_front_axle_m: 1.31                  # a [m]
    cg_to_rear_axle_m: 1.31                   # b [m]
    mass_kg: 1673.0                           # M [kg]
    yaw_inertia_kgm2: 2550.0                  # I [kg m^2]
    steering_ratio: 16.0                      # K_sw [-], delta = K_sw delta_f (eq. 2.1)
    vehicle_width_m: 2.0                      # W_v [m]
    column_stiffness_nm_per_rad: 4.583662361046586    # K_col = 0.08 N m/deg
    column_damping_nms_per_rad: 0.22918311805232927   # lambda_col = 0.004 N m s/deg
    column_inertia_kgm2: 0.04                 # wheel + column + motor (not in the thesis)
    max_power_w: 1000000.0                    # P_max [W] (Appendix B)
    drag_coefficient_kgpm: 4.0                # A C_d, F_drag = A C_d U^2 (Appendix B)
    rolling_resistance_n: 246.18195           # 0.015 M g (Appendix B gives no value)
    max_accel_mps2: 9.81                      # traction limit, 1 g (Appendix B)
