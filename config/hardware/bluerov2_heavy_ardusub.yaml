# BlueROV2 Heavy through an ArduSub flight controller (MAVLink): marine_sim is the companion
# computer / GCS; the autopilot's own mixer, arming and failsafes stay in charge of the ESCs.
# The MAVLink sink (marine_sim.backends.mavlink_sink) reads the `mavlink:` section.
vehicle: bluerov2_heavy
backend: mavlink
command_rate: 10          # [Hz] MOTOR_TEST must be refreshed at >= 4 Hz (ArduSub ends a test after a 500 ms gap)
stale_timeout: 0.3
link_timeout: 3.0         # no autopilot HEARTBEAT for this long -> link lost
mavlink:
  connection: udpin:127.0.0.1:14550
  system_id: 255
  component_id: 190
  target_system: 1
  target_component: 1
  output: motor_test
  heartbeat_rate: 1.0
# servo: the SERVOn output (1-based); the motor test sends motor n-1. pwm_min/neutral/pwm_max:
# the ESC window, which must be the vehicle file's (its ESC map turns the wire fraction into
# the pulse for the simulated hull and the wire alike); a contradiction is refused.
thrusters:
  - {name: t1, servo: 1, command: pwm, pwm_min: 1100, neutral: 1500, pwm_max: 1900}
  - {name: t2, servo: 2, command: pwm, pwm_min: 1100, neutral: 1500, pwm_max: 1900}
  - {name: t3, servo: 3, command: pwm, pwm_min: 1100, neutral: 1500, pwm_max: 1900}
  - {name: t4, servo: 4, command: pwm, pwm_min: 1100, neutral: 1500, pwm_max: 1900}
  - {name: t5, servo: 5, command: pwm, pwm_min: 1100, neutral: 1500, pwm_max: 1900}
  - {name: t6, servo: 6, command: pwm, pwm_min: 1100, neutral: 1500, pwm_max: 1900}
  - {name: t7, servo: 7, command: pwm, pwm_min: 1100, neutral: 1500, pwm_max: 1900}
  - {name: t8, servo: 8, command: pwm, pwm_min: 1100, neutral: 1500, pwm_max: 1900}
