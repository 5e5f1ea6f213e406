# BlueROV2 Heavy through an ArduSub flight controller, wrench-level: the thrusts marine_sim
# applies to the simulated hull are sent as MANUAL_CONTROL sticks through ArduSub's own mixer,
# which keeps its stabilisation, arming and failsafes. The MAVLink sink reads `mavlink:`.
vehicle: bluerov2_heavy
backend: mavlink
command_rate: 20          # [Hz] MANUAL_CONTROL rate (ArduSub times out its pilot input after 3 s)
stale_timeout: 0.3
link_timeout: 3.0         # no autopilot HEARTBEAT for this long -> link lost
mavlink:
  connection: udpin:127.0.0.1:14550
  system_id: 255
  component_id: 190
  target_system: 1
  target_component: 1
  output: manual_control  # cmd_wrench through ArduSub's own mixer (see docs/hardware.md)
  frame: vectored_6dof    # FRAME_CONFIG 2 (BlueROV2 Heavy): the mixer the sticks are solved for
  heartbeat_rate: 1.0
thrusters:                # servo: the SERVOn output (1-based); the motor test sends motor n-1
  - {name: t1, servo: 1, command: pwm}
  - {name: t2, servo: 2, command: pwm}
  - {name: t3, servo: 3, command: pwm}
  - {name: t4, servo: 4, command: pwm}
  - {name: t5, servo: 5, command: pwm}
  - {name: t6, servo: 6, command: pwm}
  - {name: t7, servo: 7, command: pwm}
  - {name: t8, servo: 8, command: pwm}
