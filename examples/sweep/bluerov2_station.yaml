# BlueROV2 Heavy holding its station in a 0.5 m/s current of random direction: a stated PID on
# the NED position error (rotated into the body frame, body surge and sway force) and a PD on
# heading (yaw moment) and depth (heave force), applied as a body wrench.
vehicle: bluerov2_heavy
samples: 100
seed: 5
initial: {z: 5.0}
environment:
  current: [{dist: uniform, low: -0.5, high: 0.5}, {dist: uniform, low: -0.5, high: 0.5}, 0]
scenario:
  type: station_keeping
  kp: 200.0
  ki: 20.0
  kd: 150.0
  kp_yaw: 20.0
  kd_yaw: 10.0
  kp_depth: 100.0
  kd_depth: 80.0
  settle_time: 20.0
  radius: 0.5
  duration: 60
