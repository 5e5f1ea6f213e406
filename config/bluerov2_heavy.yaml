# BlueROV2 Heavy (Blue Robotics), 8 T200 thrusters in the vectored-6DOF frame.
# Hull parameters: von Benzon, Sorensen, Uth, Jouffroy, Liniger, Pedersen, "An Open-Source
# Benchmark Simulator: Control of a BlueROV2 Underwater Robot", J. Mar. Sci. Eng. 10 (2022)
# 1898, Table A1 (heavy configuration; identified in a fresh-water pool). Thruster geometry:
# clydemcqueen/bluerov2_gz model, ArduSub AP_Motors6DOF factors (docs/sources.md).
#
# Units SI; body frame FRD, origin at the centre of gravity. Coefficients are POSITIVE
# MAGNITUDES (SNAME derivatives without their minus sign).
name: bluerov2_heavy
type: submerged
description: BlueROV2 Heavy ROV (8 x T200), hull from von Benzon et al. 2022.

rigid_body:
  mass: 13.5                        # [kg] with the heavy kit and ballast
  inertia: [0.26, 0.23, 0.37]       # I_xx, I_yy, I_zz about the CG [kg m^2]
  center_of_gravity: [0.0, 0.0, 0.0]

hydrostatics:
  # 0.0134 m^3 displaced: 134.7 N of buoyancy in sea water (1025 kg/m^3) against 132.4 N of
  # weight, i.e. about 0.24 kg positive, as Blue Robotics recommends trimming it; in fresh water
  # (1000 kg/m^3) it is 1.0 N heavy.
  displaced_volume: 0.0134          # [m^3]
  center_of_buoyancy: [0.0, 0.0, -0.01]  # CB 1 cm above the CG [m]
  # hull height (bounding box 0.457 x 0.575 x 0.254 m, bluerov2_gz model): buoyancy fades as
  # the vehicle breaks the surface, so at rest it floats there instead of rising on
  height: 0.254

# X_udot, Y_vdot, Z_wdot, K_pdot, M_qdot, N_rdot [kg, kg m^2] (von Benzon et al. Table A1)
added_mass: [6.36, 7.12, 18.68, 0.189, 0.135, 0.222]

damping:
  linear: [13.7, 0.0, 33.0, 0.0, 0.8, 0.0]        # X_u, Y_v, Z_w, K_p, M_q, N_r [N s/m, N m s/rad]
  quadratic: [141.0, 217.0, 190.0, 1.19, 0.47, 1.5]  # X_u|u| ... N_r|r| [N s^2/m^2, N m s^2/rad^2]

# ----------------------------------------------------------------------------- actuators
# (section owned by the actuators module; schema: marine_sim/actuators/config.py)
# Geometry: clydemcqueen/bluerov2_gz models/bluerov2_heavy/model.sdf, in FRD; numbering
# = ArduSub motor numbers M1..M8 of the Vectored_6DOF frame (FRAME_CONFIG 2). "direction" is
# where a positive (PWM > 1500) command pushes the vehicle; signs of B reproduce the ArduSub
# motor factors of AP_Motors6DOF.cpp, Vectored_6DOF (docs/sources.md; checked in
# test/actuators/test_actuators_vehicles.py).
# spin: CW prop -> +1, CCW prop -> -1 (right/left-handed about the thrust direction): OUR
# reading of the "CW/CCW" labels (not stated in the sources); it only sets the sign of the
# small reaction torques, which cancel in pairs.
# Blue Robotics T200, fitted to "T200-Public-Performance-Data-10-20V-September-2019"
# (docs/sources.md; fit script: marine_sim/actuators/t200.py, checked by the tests):
#  - propeller, bollard: T = k n|n|, k = 0.0146 (forward) / 0.0116 (reverse) N/(rev/s)^2
#    (typical values of fits to those data; reverse/forward 79 %); no inflow term (the data are
#    bollard pull only); taken to hold at 1025 kg/m^3 (the tank density is not stated);
#  - shaft torque Q = c n|n|, c = 8.21e-5 / 8.39e-5 N m/(rev/s)^2, and the dc motor
#    R = 0.447 ohm, K = 0.01189 V s/rad, b = 7.8e-6 N m s/rad, dead zone 0.905 V: least-squares
#    fit of the rpm and battery current vs PWM at 12 V and 16 V (ESC as ideal buck converter:
#    V_motor = u V_supply, I_batt = |u| i); it reproduces the 11-row table within ~5 % in rpm
#    (above 1000 rpm), 17 % in thrust (worst at 16 V, 1300-1700 us) and 12 % in current.
#    The PWM "deadband" of the data (+-36 us at 12 V, +-28 us at 16 V) is this voltage dead
#    zone (1.08 V and 1.12 V), so the ESC itself has none.
#  - inertia J = 5e-5 kg m^2 (rotor + propeller + entrained water): ASSUMED, not measured;
#    current limit 30 A (Blue Robotics Basic ESC rating): ASSUMED; voltage limit 20 V (the data
#    range); speed limits 3931 / 3783 rpm (max at 20 V).
#  - ESC: 1100-1900 us, 1500 neutral (Blue Robotics Basic ESC), supply 16 V (4S pack, the 16 V
#    data).
thrusters:
  - name: t1
    position: [0.14, 0.092, 0.0]
    direction: [-0.707, 0.707, 0]
    spin: -1                          # CCW
    propeller: &t200_propeller
      thrust_coefficient: [0.0146, 0.0116]
      torque_coefficient: [8.21e-5, 8.39e-5]
      reference_density: 1025.0
    motor: &t200_motor {model: dc, resistance: 0.447, motor_constant: 0.01189, inertia: 5.0e-5,
                        friction: 7.8e-6, time_constant: 0.05}
    limits: &t200_limits {speed: [65.52, 63.05], voltage: 20.0, current: 30.0}
    dead_zone: 0.905
    esc: &t200_esc {pwm_min: 1100, pwm_max: 1900, neutral: 1500, deadband: 0, output: voltage,
                    supply_voltage: 16.0}
  - name: t2
    position: [0.14, -0.092, 0.0]
    direction: [-0.707, -0.707, 0]
    spin: -1                          # CCW
    propeller: *t200_propeller
    motor: *t200_motor
    limits: *t200_limits
    dead_zone: 0.905
    esc: *t200_esc
  - name: t3
    position: [-0.15, 0.092, 0.0]
    direction: [0.707, 0.707, 0]
    spin: 1                          # CW
    propeller: *t200_propeller
    motor: *t200_motor
    limits: *t200_limits
    dead_zone: 0.905
    esc: *t200_esc
  - name: t4
    position: [-0.15, -0.092, 0.0]
    direction: [0.707, -0.707, 0]
    spin: 1                          # CW
    propeller: *t200_propeller
    motor: *t200_motor
    limits: *t200_limits
    dead_zone: 0.905
    esc: *t200_esc
  - name: t5
    position: [0.118, 0.215, -0.064]
    direction: [0, 0, 1]
    spin: -1                          # CCW
    propeller: *t200_propeller
    motor: *t200_motor
    limits: *t200_limits
    dead_zone: 0.905
    esc: *t200_esc
  - name: t6
    position: [0.118, -0.215, -0.064]
    direction: [0, 0, 1]
    spin: 1                          # CW
    propeller: *t200_propeller
    motor: *t200_motor
    limits: *t200_limits
    dead_zone: 0.905
    esc: *t200_esc
  - name: t7
    position: [-0.118, 0.215, -0.064]
    direction: [0, 0, 1]
    spin: 1                          # CW
    propeller: *t200_propeller
    motor: *t200_motor
    limits: *t200_limits
    dead_zone: 0.905
    esc: *t200_esc
  - name: t8
    position: [-0.118, -0.215, -0.064]
    direction: [0, 0, 1]
    spin: -1                          # CCW
    propeller: *t200_propeller
    motor: *t200_motor
    limits: *t200_limits
    dead_zone: 0.905
    esc: *t200_esc

# Navigation sensors (imu, depth, odometry: the built-in defaults of marine_sim/sensors/config.py).
# Mounts in body FRD [m] relative to the CG origin (frame bounding box 0.457 x 0.575 x 0.254 m).
sensors:
  dvl:
    # Water Linked DVL A50 (docs.waterlinked.com/dvl, dvl-a50): 0.05-50 m altitude, 22.5 deg
    # Janus beams, 4-26 Hz ping rate, axes x forward (LED) / y right / z down. Under the frame,
    # aft of centre, LED forward (the usual BlueROV2 bracket position).
    position: [-0.17, 0.0, 0.12]
    rate: 10                         # A50 range mode 1 (0.3-3 m) pings at 10 Hz
    beam_angle: 0.392699             # 22.5 deg [rad]
    beam_azimuth: 0.785398           # beams at 45 deg to x (the covariance does not depend on it)
    beam_velocity_noise: 0.005       # [m/s] per beam; assumed (A50: +-0.1 cm/s long-term accuracy)
    beam_range_noise: 0.01           # [m] per beam; assumed
    min_altitude: 0.05
    max_altitude: 50.0
  altimeter:
    # Blue Robotics Ping2 echo sounder (bluerobotics.com/learn/ping-sonar-technical-guide):
    # 100 m range, 25 deg beam width, 0.5 % of range resolution. Front of the frame, looking down
    # (sensor x axis pitched -90 deg onto body +z).
    position: [0.15, 0.0, 0.12]
    orientation: [0.0, -1.570796, 0.0]
    rate: 10
    min_range: 0.5                   # [m] assumed (transducer ring-down / blanking)
    max_range: 100.0
    field_of_view: 0.436332          # 25 deg [rad]
    range_noise: 0.01                # [m] assumed
    range_noise_fraction: 0.005      # 0.5 % of range
  magnetometer:
    # The flight controller's magnetometer in the electronics tube (Blue Robotics Navigator:
    # MEMSIC MMC5983MA, 0.4 mG = 40 nT RMS noise per its datasheet; 0.1 uT used here for the
    # thruster-motor environment). Earth field: WMM-2025 at the origin below, epoch 2025.5
    # (pygeomag 1.1.0): F 45872 nT, I 58.471 deg, D +11.382 deg.
    position: [0.0, 0.0, -0.05]
    rate: 50
    intensity: 45.872e-6             # [T]
    inclination: 1.020512            # [rad]
    declination: 0.198659            # [rad]
    noise: 0.1e-6                    # [T]
  gnss:
    # u-blox M8-class receiver (NEO-M8 datasheet: 2.5 m CEP horizontal -> 2.12 m per axis,
    # 0.05 m/s velocity) on a 0.27 m mast above the frame: floating at the surface (0.24 kg
    # positive, origin about 0.12 m deep) the antenna is in the air, submerged it has no fix.
    position: [-0.1, 0.0, -0.40]
    rate: 5
    origin_latitude: 33.7361         # NED origin: Port of Los Angeles (near Blue Robotics,
    origin_longitude: -118.2620      # Torrance CA), an example site [deg WGS-84]
    origin_altitude: 0.0
    horizontal_noise: 2.12
    vertical_noise: 3.2              # assumed 1.5 x horizontal (no datasheet figure)
    velocity_noise: 0.05
