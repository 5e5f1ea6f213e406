# 10/10 zig-zag of REMUS 100 (IMO MSC.137(76) style; length 1.6 m for the overshoot limits),
# with the rudder's lift slope and the yaw damping uncertain.
vehicle: remus100
samples: 200
seed: 7
integration_step: 0.002
parameters:
  fins[0].cl_alpha: {dist: uniform, low: 0.4, high: 0.6}
  damping.linear[5]: {dist: normal, std: 0.75}
initial: {u: 1.5, z: 5.0}
scenario:
  type: zigzag
  mode: rpm
  approach: {thrusters: [1200]}
  steer: {fins: [1, 0]}
  rudder_deg: 10
  heading_deg: 10
  approach_time: 10
  duration: 60
  length: 1.6
