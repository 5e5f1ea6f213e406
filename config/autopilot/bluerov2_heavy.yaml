# Autopilot outputs -> BlueROV2 Heavy thrusters (schema: marine_sim/autopilot/channel_map.py).
#
# ArduSub, FRAME_CONFIG 2 (Vectored_6DOF): SERVO1..8 drive motors M1..M8 (default
# SERVOn_FUNCTION = Motor n). config/bluerov2_heavy.yaml numbers its thrusters t1..t8 as those
# motors and gives each thruster's `direction` as where a pulse above neutral pushes, chosen
# so that r x F reproduces the AP_Motors6DOF factors (docs/sources.md): e.g.
# M5..M8 have throttle factor -1 and direction (0, 0, +1) FRD, so an ascend command drives
# them BELOW 1500 us and a pulse above 1500 pushes the vehicle down (SIM_Submarine.cpp
# agrees: linear z = -throttle_factor). Hence direction +1 on every channel, with
# MOTn_DIRECTION = 1 (ArduSub applies MOTn_DIRECTION itself before the pulse leaves).
#
# PX4 >= 1.14, airframe 1022_gazebo-classic_uuv_bluerov2_heavy (SITL) / 60002_uuv_bluerov2_heavy
# (control allocation, CA_AIRFRAME 7, CA_R_REV 255: every output -1..1). MAIN1..8
# (controls[0..7]) are the same physical motors as ArduSub's M1..M8 (docs/sources.md). PX4
# pushes output i along its CA_ROTORi_A* axis for u > 0, so each direction below is the sign of
# (CA axis . the vehicle file's direction), from that airframe's defaults
# (PX4-Autopilot ROMFS/px4fmu_common/init.d-posix/airframes/1022_gazebo-classic_uuv_bluerov2_heavy):
#   rotor0 (1,-1,0) vs t1 (-.707,.707,0): -1   rotor4 (0,0,-1) vs t5 (0,0,1): -1
#   rotor1 (1, 1,0) vs t2 (-.707,-.707,0): -1  rotor5 (0,0, 1) vs t6: +1
#   rotor2 (1, 1,0) vs t3 ( .707,.707,0): +1   rotor6 (0,0, 1) vs t7: +1
#   rotor3 (1,-1,0) vs t4 ( .707,-.707,0): +1  rotor7 (0,0,-1, the default axis) vs t8: -1
# (The map shipped before had -1 on all eight, the signs of the legacy <= 1.13 vectored6dof
# mixer: with control allocation it reversed t3, t4, t6, t7, i.e. the stern horizontals' yaw.)
# If you changed CA_ROTORi_A*, flip that thruster here.
# NOT for PX4 <= 1.13 / the HippoCampus v1.11 line: those fill the outputs they do not drive
# (index 4 = -1, 5..15 = -3 while armed); the link sees indices 4..7 never move and refuses.
vehicle: bluerov2_heavy
ardupilot:
  frame: vectored_6dof
  thrusters:
    t1: {channel: 1, direction: 1}
    t2: {channel: 2, direction: 1}
    t3: {channel: 3, direction: 1}
    t4: {channel: 4, direction: 1}
    t5: {channel: 5, direction: 1}
    t6: {channel: 6, direction: 1}
    t7: {channel: 7, direction: 1}
    t8: {channel: 8, direction: 1}
px4:
  airframe: 1022_gazebo-classic_uuv_bluerov2_heavy
  px4_version: ">=1.14"
  mav_type: 12
  thrusters:
    t1: {control: 0, direction: -1}
    t2: {control: 1, direction: -1}
    t3: {control: 2, direction: 1}
    t4: {control: 3, direction: 1}
    t5: {control: 4, direction: -1}
    t6: {control: 5, direction: 1}
    t7: {control: 6, direction: 1}
    t8: {control: 7, direction: -1}
