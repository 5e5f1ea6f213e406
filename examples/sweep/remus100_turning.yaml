# 1,000 turning circles of REMUS 100 (docs/usage.md, "Sweeps"): the rudder at its 15 deg limit after
# 20 s of approach at 1200 rpm, yaw damping N_r and added mass N_rdot varied by about 10 %, and
# a random horizontal current.
vehicle: remus100
samples: 1000
seed: 2026
integration_step: 0.002
parameters:
  damping.linear[5]: {dist: normal, std: 0.75}      # N_r [N m s/rad], mean: the file's 7.454
  added_mass[5]: {dist: uniform, low: 3.1, high: 3.75}  # N_rdot [kg m^2] (file: 3.426)
environment:
  current: [{dist: normal, mean: 0.0, std: 0.05}, {dist: normal, mean: 0.0, std: 0.05}, 0]
initial: {u: 1.5, z: 5.0}
scenario:
  type: turning_circle
  mode: rpm
  approach: {thrusters: [1200]}
  steer: {fins: [1, 0]}          # rudder [rad] per rad of rudder
  rudder_deg: 15
  approach_time: 20
  duration: 90
  steady_window: 20
metrics: [advance, transfer, tactical_diameter, steady_turn_rate, steady_diameter, final_z]
trajectories: 20
