# PX4 outputs -> HippoCampus thrusters (schema: marine_sim/autopilot/channel_map.py).
#
# Fits: PX4 v1.11 (HippoCampusRobotics/Firmware 44fc8bf46c, the line run in the reference
# traces) and the mixer-era PX4 releases up to 1.13 with airframe 1021_uuv_hippocampus (SITL)
# / 60001_uuv_hippocampus, mixer uuv_x (uuv_x_sitl.main.mix): 4 outputs, each
# +-0.4 (roll, pitch, yaw, thrust), no heave input. controls[0..3] = MAIN1..4 = rotor_0..3 of
# PX4's Gazebo model = t1..t4 of config/hippocampus.yaml; a positive output is forward thrust
# (thrust 0.5 -> 0.2 on all four in the trace): direction +1 everywhere.
# PX4 fills what it does not drive: index 4 = -1, 5..15 = -3 while armed, all 0 disarmed; they
# are not mapped here, and the link checks that indices 0..3 move once armed.
# Not checked against PX4 >= 1.14 (control allocation; HippoCampus there is CA_AIRFRAME 7 with
# its own CA_ROTORi_* and PWM_MAIN_FUNCn: verify the order and signs before using this map).
vehicle: hippocampus
px4:
  airframe: 1021_uuv_hippocampus
  px4_version: "1.11 (mixer era <= 1.13)"
  mav_type: 12
  thrusters:
    t1: {control: 0, direction: 1}
    t2: {control: 1, direction: 1}
    t3: {control: 2, direction: 1}
    t4: {control: 3, direction: 1}
