# URIS 1 m depth step under a stated PID (Z = kp e + ki int(e) + kd de/dt on the body heave
# force; e = z_ref - z [m]), with the heave damping and the buoyancy uncertain.
vehicle: uris
samples: 200
seed: 3
parameters:
  damping.linear[2]: {dist: normal, std: 2.0}
  hydrostatics.buoyancy: {dist: normal, std: 1.5}
scenario:
  type: depth_step
  heave: {wrench: [0, 0, 1, 0, 0, 0]}
  step: 1.0
  step_time: 2.0
  kp: 60.0
  ki: 5.0
  kd: 40.0
  duration: 40
