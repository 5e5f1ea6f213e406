# Three vehicles in one world: two BlueROV2 Heavy and the URIS AUV on one clock and one TF
# tree rooted at `world` (each vehicle's odom frame is static in it, at its start pose).
# Run it without ROS: `marine-sim world fleet --duration 10`; with ROS:
# `simulator --ros-args -p world:=fleet` (topics /rov1/odom, /rov2/odom, /auv/odom, ...).
# Schema: marine_sim/vehicle/world.py.
frame: world
environment:
  water_density: 1025.0       # [kg/m^3] sea water
  current: [0.0, 0.0, 0.0]    # N, E, D [m/s]
  seabed_depth: 20.0          # [m] flat seabed
vehicles:
  - {name: rov1, vehicle: bluerov2_heavy, start: [0.0, 0.0, 2.0, 0.0]}
  - {name: rov2, vehicle: bluerov2_heavy, start: [5.0, 0.0, 2.0, 0.0]}
  - {name: auv, vehicle: uris, start: [0.0, 5.0, 1.0, 1.57]}
