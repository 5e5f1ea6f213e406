# ArduSub in the loop: every sample boots a real ArduSub SITL (MARINE_SIM_ARDUSUB_SITL, its
# parameter file MARINE_SIM_ARDUSUB_DEFAULTS) on the drawn BlueROV2 Heavy, arms it in
# ALT_HOLD, holds 5 m, then steps to 6 m.  marine-sim sweep THIS.yaml --out alt_hold/
# (docs/usage.md, "Autopilots in the campaign").
vehicle: bluerov2_heavy
samples: 200
seed: 1
parameters:
  # buoyancy +-10 % (0.0134 m^3 displaced: 134.7 N in sea water against 132.4 N of weight)
  hydrostatics.displaced_volume: {dist: uniform, low: 0.01206, high: 0.01474}
environment:
  # a current of up to 0.3 m/s from the north; the vehicle's heading is drawn, so the
  # current meets it from any side
  current: [{dist: uniform, low: 0.0, high: 0.3}, 0, 0]
initial:
  yaw: {dist: uniform, low: -3.14159, high: 3.14159}
scenario:
  type: ardusub_alt_hold
  depth: 5.0               # [m] ALT_HOLD target below the boot depth
  step: 1.0                # [m] then 1 m deeper
  arm_time: 45.0           # [s] EKF on GPS from about 40 s
  hold_settle: 15.0         # [s] to dive from the surface to 5 m
  hold_window: 10.0
  step_duration: 20.0
  frame_rate: 400           # [Hz] SIM_RATE_HZ (SITL's default 1200): a third of the lockstep
                            # round trips, which a loaded machine makes the cost of a sample
  speedup: 100
  timeout: 3600             # [s wall] per sample (a loaded machine: see docs/usage.md)
  parameters:              # the autopilot's gains, drawn per sample (PARAM_SET before arming)
    PSC_POSZ_P: {dist: uniform, low: 2.0, high: 4.0}     # sub.parm: 3
    ATC_ANG_YAW_P: {dist: uniform, low: 3.0, high: 6.0}  # ArduPilot default 4.5
