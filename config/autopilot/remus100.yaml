# Autopilot outputs -> REMUS 100 propeller and fins (schema: marine_sim/autopilot/channel_map.py).
#
# Vehicle-file conventions this map is written against (config/remus100.yaml):
#  - propeller: direction (1, 0, 0) FRD, speed-output ESC 1100 / 1500 / 1900 us (our choice:
#    PVS commands rpm), so a pulse above 1500 us (u > 0) is forward thrust;
#  - rudder: axis (0, 0, -1), chord aft: positive deflection = trailing edge to starboard ->
#    fin lift to port at x = -0.8 m -> positive yaw moment N: turns to STARBOARD (r > 0);
#  - stern_plane: axis (0, 1, 0), chord aft: positive deflection = trailing edge down -> fin
#    lift up at x = -0.8 m -> negative pitch moment M: NOSE DOWN (pitch angle falls).
#  - both fins: +-0.261799 rad (15 deg). The fins take their lift from the local flow: they
#    only steer when the vehicle moves through the water.
#
# ArduPilot: a torpedo is flown as ArduPlane (SITL JSON backend), the ArduPlane default output
# layout (SERVO1 aileron, unused here: the REMUS has no separate roll control):
#  - SERVO2_FUNCTION 19 (Elevator): ArduPlane's elevator output is positive (pulse above
#    SERVO2_TRIM, SERVO2_REVERSED 0) for a NOSE-UP demand; the stern plane's positive is nose
#    down, hence direction -1. 1100 / 1500 / 1900 us = -15 / 0 / +15 deg of nose-up command
#    (SERVO2_MIN / TRIM / MAX; ArduPlane's +-4500 centidegree servo range spans MIN..MAX).
#  - SERVO3_FUNCTION 70 (Throttle): above SERVO3_TRIM = forward thrust, direction +1.
#    SAFETY: set THR_MIN -100 (reverse thrust) with SERVO3_TRIM 1500, so that zero throttle is
#    the 1500 us neutral. With THR_MIN 0 ArduPlane sends zero throttle as SERVO3_MIN (1100 us),
#    which this speed ESC reads as FULL REVERSE.
#  - SERVO4_FUNCTION 21 (Rudder): positive (above SERVO4_TRIM) for a yaw-right demand, nose to
#    starboard = the rudder's positive: direction +1.
#  Pulses outside 1100..1900 us (0 on a disabled output, 1000 us while ArduPilot boots) leave
#  the propeller at neutral and the fins at zero.
#
# PX4 (>= v1.14, control allocation, CA_AIRFRAME 1 Fixed-wing; there is no stock PX4 torpedo
# airframe, so these outputs are our choice): HIL_ACTUATOR_CONTROLS controls[i] = MAIN(i+1).
#  - controls[0] = MAIN1, PWM_MAIN_FUNC1 101 (Motor 1), CA_ROTOR0 thrust axis forward: +1 =
#    forward, direction +1. Reversible only with CA_R_REV bit 0 set (PX4 then sends -1..1;
#    otherwise 0..1, forward only).
#  - controls[1] = MAIN2, PWM_MAIN_FUNC2 201 (Servo 1 = CA_SV_CS0, CA_SV_CS0_TYPE 4 Rudder,
#    CA_SV_CS0_TRQ_Y +1): +1 = positive yaw torque (FRD) = nose to starboard: direction +1.
#  - controls[2] = MAIN3, PWM_MAIN_FUNC3 202 (Servo 2 = CA_SV_CS1, CA_SV_CS1_TYPE 3 Elevator,
#    CA_SV_CS1_TRQ_P +1): +1 = positive pitch torque (FRD) = nose up: direction -1.
#  -1..1 maps linearly to -15..+15 deg of the command. If your CA_SV_CSn_TRQ_* sign is
#  negative, flip that fin's direction here. Indices 3..15 are ignored.
vehicle: remus100
ardupilot:
  frame: plane
  thrusters:
    propeller: {channel: 3, direction: 1, function: 70}        # Throttle
  fins:
    stern_plane: {channel: 2, pwm_min: 1100, pwm_trim: 1500, pwm_max: 1900, direction: -1,
                  function: 19}                                 # Elevator
    rudder: {channel: 4, pwm_min: 1100, pwm_trim: 1500, pwm_max: 1900, direction: 1,
             function: 21}                                      # Rudder
px4:
  airframe: fixed_wing_control_allocation
  px4_version: ">=1.14"
  thrusters:
    propeller: {control: 0, direction: 1, function: 101}       # Motor 1
  fins:
    rudder: {control: 1, direction: 1, function: 201}          # Servo 1: CA_SV_CS0 Rudder
    stern_plane: {control: 2, direction: -1, function: 202}    # Servo 2: CA_SV_CS1 Elevator
