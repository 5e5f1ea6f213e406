# Maritime Robotics Otter USV (2.0 m catamaran) as modelled in Fossen's Python Vehicle
# Simulator (PVS @ c717e07, vehicles/otter.py; docs/sources.md), with
# the 25 kg payload treated as mass (combined CG and inertia, equilibrium at the loaded draft)
# instead of PVS's payload force, which makes PVS's Otter creep forward with zero thrust
# (PVS quirk 14 of docs/sources.md). Hydrostatics are PVS's: waterplane area of the two
# pontoons, GM_T, GM_L and the centre of flotation 0.2 m aft. PVS's choices (payload force,
# restoring linear in the angles, 1.05 L cross-flow at rho = 1026) can be switched on one by
# one with a `pvs_compatibility:` section (docs/vehicles.md); with them and PVS's mass properties this
# file follows PVS's Otter within millimetres over 200 s (test/core/test_core_pvs_compat.py).
#
# Units SI; body frame FRD, origin midships on the centreline at the (loaded) equilibrium
# waterline, so z = 0 is floating at rest. Coefficients are POSITIVE MAGNITUDES.
name: otter
type: surface
description: Otter USV (Maritime Robotics), 2 propellers, PVS model without the payload creep.

rigid_body:
  mass: 80.0                        # hull 55 kg + payload 25 kg [kg]
  # About the combined CG: hull 55 kg with radii of gyration (0.4 B, 0.25 L, 0.25 L) about its
  # CG (0.2, 0, -0.2) plus the payload as a point mass at (0.05, 0, -0.35), moved to the
  # combined CG by the parallel-axis theorem [kg m^2]
  inertia:
    - [10.65104, 0.0, -0.38672]
    - [0.0, 14.52344, 0.0]
    - [-0.38672, 0.0, 14.13672]
  center_of_gravity: [0.153125, 0.0, -0.246875]   # combined CG [m]

hydrostatics:
  waterplane_area: 0.75             # 2 pontoons x C_w B_pont L = 2 x 0.375 [m^2]
  gm_t: 1.2325                      # transverse metacentric height [m]
  gm_l: 3.1113                      # longitudinal metacentric height [m]
  center_of_flotation_x: -0.2       # LCF [m]
  # weight = buoyancy = m g at the equilibrium draft (0.195 m)

# -X_udot = 0.1 m, -Y_vdot = 1.5 m, -Z_wdot = m (m = hull 55 kg), 0.2, 0.8, 1.7 x PVS's
# inertia diagonal  [kg, kg m^2]
added_mass: [5.5, 82.5, 55.0, 3.3358, 17.213, 25.674]

damping:
  # X_u = 24.4 g / U_max (U_max = 6 kn), Y_v = M22 / 1 s, Z_w = 2 0.3 w3 M33,
  # K_p = 2 0.2 w4 M44, M_q = 2 0.4 w5 M55, N_r = M66 / 1 s  [N s/m, N m s/rad]
  linear: [77.554, 162.5, 605.40, 62.065, 266.60, 42.651]
  quadratic: [0, 0, 0, 0, 0, 426.51]   # PVS's extra yaw term 10 |N_r| |r| r [N m s^2/rad^2]

cross_flow_drag:                    # sway/yaw strip theory over one pontoon, as PVS
  length: 2.0
  draft: 0.19512                    # T = V / (2 C_b B_pont L) [m]
  beam: 0.25                        # pontoon beam: Hoerner C_D(B/2T = 0.64) = 1.004
  strips: 20

# Wind loads (marine_sim/core/wind.py): projected areas above the waterline estimated from the
# Otter's published dimensions (2.00 x 1.08 m, hull and electronics box about 0.35 m above the
# water: A_F ~ 1.08 x 0.35, A_L ~ 2.0 x 0.35) and the mid-range coefficients of Fossen's
# approximation for ships (Handbook of Marine Craft Hydrodynamics and Motion Control, 2021,
# ch. 10: c_x 0.5-0.9, c_y 0.7-0.95, c_n 0.05-0.2). Estimates, not measurements.
wind_loads:
  frontal_area: 0.38
  lateral_area: 0.70
  length: 2.0
  coefficients: {cx: 0.7, cy: 0.8, cn: 0.1}
  source: estimated; coefficient ranges Fossen (2021) ch. 10
# No wave_excitation section: the default Froude-Krylov box of the cross-flow length (2.0 m),
# the draft (0.195 m) and the waterplane area (beam 0.375 m) (docs/environment.md).

# ----------------------------------------------------------------------------- actuators
# (section owned by the actuators module; schema: marine_sim/actuators/config.py)
# Two stern propellers, PVS otter.py:135-140, converted to SI rev/s:
#   T = k n|n|, k_pos = 0.01108 N/(rad/s)^2 = 0.43742 N/(rev/s)^2,
#               k_neg = 0.006445 N/(rad/s)^2 = 0.25444 N/(rev/s)^2 (reverse asymmetry);
#   n_max = 103.931 rad/s = 16.541 rev/s, n_min = -101.737 rad/s = -16.192 rev/s
#   (bollard 119.7 N forward, 66.7 N reverse per propeller); lag T_n = 0.1 s (otter.py:91).
# Lever arms l1 = -0.395 m (port), l2 = +0.395 m (starboard). x = -1.0 m (transom) is our
# choice; it does not enter the wrench of an x-directed thrust. z = 0 keeps PVS's "no heel or
# trim moment from thrust" (PVS quirk 15 of docs/sources.md, chosen consciously: the pods' depth is
# not in the source; set z > 0 to add the trim moment). No inflow (Va) dependence in PVS.
thrusters:
  - name: port
    position: [-1.0, -0.395, 0.0]
    direction: [1, 0, 0]
    propeller: {thrust_coefficient: [0.43742, 0.25444], reference_density: 1025.0}
    motor: {model: lag, time_constant: 0.1}
    limits: {speed: [16.541, 16.192]}
  - name: starboard
    position: [-1.0, 0.395, 0.0]
    direction: [1, 0, 0]
    propeller: {thrust_coefficient: [0.43742, 0.25444], reference_density: 1025.0}
    motor: {model: lag, time_constant: 0.1}
    limits: {speed: [16.541, 16.192]}

# Navigation sensors (imu, depth, odometry: the built-in defaults of marine_sim/sensors/config.py).
# Mounts in body FRD [m] relative to the waterline origin; no DVL/altimeter on the surface craft.
sensors:
  magnetometer:
    # In the electronics box on deck; noise 0.1 uT assumed. Earth field: WMM-2025 at the origin
    # below, epoch 2025.5 (pygeomag 1.1.0): F 52243 nT, I 74.941 deg, D +5.038 deg.
    position: [0.2, 0.0, -0.30]
    rate: 50
    intensity: 52.243e-6             # [T]
    inclination: 1.307967            # [rad]
    declination: 0.087932            # [rad]
    noise: 0.1e-6                    # [T]
  gnss:
    # Antenna on the Otter's mast (the real Otter carries a GNSS receiver/compass; here a
    # u-blox M8-class single antenna: 2.5 m CEP, 0.05 m/s), always above water when afloat.
    position: [0.0, 0.0, -0.90]
    rate: 5
    origin_latitude: 63.4380         # NED origin: Trondheim harbour (Maritime Robotics / NTNU)
    origin_longitude: 10.3990
    origin_altitude: 0.0
    horizontal_noise: 2.12
    vertical_noise: 3.2              # assumed 1.5 x horizontal
    velocity_noise: 0.05
