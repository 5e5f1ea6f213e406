# 1,000 URIS turning circles with the surge added mass and damping that `marine-sim identify`
# found, drawn jointly from its covariance (docs/usage.md, "Sweeps", worked example), and the yaw
# damping N_r uncertain by 10 %. The turn: a constant 8 N surge force and, after 5 s, a 0.6 N m
# yaw moment (35 deg of "rudder" at 1 N m per rad).
vehicle: uris
samples: 1000
seed: 2026
identified:
  - file: ../../out/identify/surge.json     # marine-sim identify ... --method integral --json
    dof: surge
    terms: [mass_eff, linear_damping]       # the quadratic term is not significant there
parameters:
  damping.linear[5]: {dist: normal, std: 0.25}
initial: {u: 0.5}
scenario:
  type: turning_circle
  approach: {wrench: [8.0, 0, 0, 0, 0, 0]}
  steer: {wrench: [0, 0, 0, 0, 0, 1.0]}
  rudder_deg: 35
  approach_time: 5
  duration: 60
trajectories: 20
