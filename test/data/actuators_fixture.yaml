# Fixture for test_actuators*.py: a vehicle-file fragment with every thruster/fin form.
thrusters:
  - name: dc1
    position: [0.2, 0.1, 0.05]
    direction: [1, 0, 0]
    spin: 1
    propeller:
      diameter: 0.1
      kt: [0.45, -0.4]
      kt_reverse: [0.35, -0.3]
      kq: [0.07, -0.05]
      kq_reverse: [0.06, -0.04]
      wake_fraction: 0.1
      thrust_deduction: 0.05
    motor: {model: dc, resistance: 0.5, motor_constant: 0.02, inertia: 2.0e-4, friction: 1.0e-5}
    limits: {speed: 60.0, voltage: 16.0, current: 30.0}
    dead_zone: 0.5
    esc: {deadband: 20, output: voltage}
  - name: lag1
    position: [-0.3, -0.1, 0.0]
    direction: [0, 1, 1]
    propeller:
      thrust_coefficient: [0.02, 0.015]
      advance_coefficient: [0.01, 0.008]
      torque_coefficient: [0.0004, 0.0003]
    motor: {model: lag, time_constant: 0.1}
    limits: {speed: [40.0, 35.0], voltage: 12.0}
  - name: static1
    position: [0.0, 0.0, 0.3]
    direction: [0, 0, -1]
    motor: {model: static, thrust_per_volt_squared: [0.2, 0.15]}
    limits: {speed: 50.0, voltage: 12.0}
fins:
  - name: rudder
    position: [-0.8, 0.0, 0.0]
    axis: [0, 0, -1]
    area: 0.02
    cl_alpha: 3.0
    stall_angle: 0.3
    cd0: 0.01
    induced_drag: 0.1
    max_deflection: 0.4
    max_rate: 2.0
    time_constant: 0.1
