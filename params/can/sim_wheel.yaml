# CAN mapping of the simulator wheel (params/can/sim_wheel.dbc) to driver_sim's roles.
# role value (SI) = sign * scale * physical + offset, physical = what the DBC decodes.
# Adapt to your hardware: point dbc: at your device's DBC and name its messages/signals
# here; flip sign: for a device that counts clockwise positive; set offset: to re-centre.
# Integer roles (counter, status, enable, enabled) take only signal:. See docs/can.md.
description: driver_sim emulated / reference steering wheel with pedal box, 500 Hz
dbc: sim_wheel.dbc
frames:
  wheel:                                   # device -> host, required
    message: WHEEL_STATE
    roles:
      angle: {signal: WheelAngle, scale: 0.017453292519943295, sign: 1.0, offset: 0.0}
      rate: {signal: WheelRate, scale: 0.017453292519943295}      # deg/s -> rad/s
      motor_torque: {signal: MotorTorque}                          # N m
      counter: {signal: Counter}
  pedals:                                  # device -> host, optional
    message: PEDALS
    roles:
      throttle: {signal: Throttle, scale: 0.01}                    # % -> 0..1
      brake: {signal: Brake, scale: 0.01}
      counter: {signal: Counter}
  status:                                  # device heartbeat, optional
    message: DEVICE_STATUS
    roles:
      status: {signal: Status}             # 0 OK, 1 NOT_READY, 2 FAULT, 3 ESTOP
      enabled: {signal: MotorEnabled}
      counter: {signal: Counter}
  torque:                                  # host -> device, required
    message: TORQUE_DEMAND
    roles:
      torque: {signal: TorqueDemand, sign: 1.0}                    # N m, + turns left
      enable: {signal: MotorEnable}
      counter: {signal: Counter}
