# ROMEO ROV (Institute for Naval Automation, CNR-IAN, Genova), as presented in the lecture
# "Modeling of Marine Vehicles for Robotic Applications" (Indiveri 2004, pages 63-78;
# docs/sources.md).
# The lecture gives: about 450 kg; height 1 m, width 0.9 m, length
# 1.3 m; 8 thrusters, over-actuated; slow (u < 1 m/s); drag, added mass and restoring dominant;
# thrust tau = C_t V|V| (motor dynamics neglected, p. 71); and the heave identification from five
# Antarctic experiments (1997-98, depth meter at 10 Hz): eta model k_w = 50 +- 12 N s/m,
# k_w|w| = 424 +- 28 N s^2/m^2, upward thrust efficiency eta = 0.57 +- 0.03 (p. 76).
#
# SEED marks a figure taken from the lecture; every other coefficient is an APPROXIMATION, stated
# next to it with its source. This is a plausible ROMEO for simulation and for testing the
# identification, not the real vehicle's data.
#
# Units SI; body frame FRD, origin at the centre of gravity. Coefficients are POSITIVE
# MAGNITUDES (SNAME derivatives without their minus sign).
name: romeo
type: submerged
description: ROMEO ROV (CNR-IAN), 8 thrusters, heave from its lecture's eta model, rest approximated.

rigid_body:
  mass: 450.0                       # SEED ("weight approx. 450 kg") [kg]
  # APPROXIMATION: a solid box of the lecture's 1.3 x 0.9 x 1.0 m (L x W x H) with that mass,
  # I = m/12 (b^2 + c^2) about each axis (the real frame's mass sits in 3 canisters)
  inertia: [67.875, 100.875, 93.75]  # I_xx, I_yy, I_zz about the CG [kg m^2]
  center_of_gravity: [0.0, 0.0, 0.0]

hydrostatics:
  # APPROXIMATION: trimmed neutral (W = B), as the lecture's experiment 3; its experiments 1-2
  # (positive) and 4-5 (negative buoyancy) change the ballast (examples/romeo_heave.py).
  # The buoyancy defaults to the weight.
  center_of_buoyancy: [0.0, 0.0, -0.1]  # APPROXIMATION: CB 0.1 m above the CG (floats on top)
  height: 1.0                       # SEED (hull height): buoyancy fades at the surface

# APPROXIMATION: Lamb's added mass of the ellipsoid inscribed in the lecture's box, semi-axes
# a = 0.65, b = 0.45, c = 0.5 m, rho = 1025 (Lamb, Hydrodynamics, 6th ed. 1932, §115 and §373;
# Imlay, DTMB report 1528, 1961): with alpha0 = abc int_0^inf dl/((a^2+l) D), D =
# sqrt((a^2+l)(b^2+l)(c^2+l)) (beta0, gamma0 likewise; alpha0 + beta0 + gamma0 = 2) and
# V = 4/3 pi abc = 0.6126 m^3: X_udot = alpha0/(2 - alpha0) rho V, ... and
# K_pdot = rho V/5 (b^2 - c^2)^2 (gamma0 - beta0) / (2 (b^2 - c^2) + (b^2 + c^2)(beta0 - gamma0))
# (M_qdot, N_rdot cyclically). alpha0, beta0, gamma0 = 0.50717, 0.79190, 0.70093.
# (test/identification/test_identification_romeo.py recomputes them.) An open frame has less, a faired one about this.
added_mass: [213.33, 411.60, 338.81, 0.479, 3.373, 6.605]  # X_udot ... N_rdot [kg, kg m^2]

damping:
  # Heave: SEED, the eta model (k_w = 50, k_w|w| = 424). The other DOFs: APPROXIMATION, the
  # same drag per unit of projected area as heave (top view 1.3 x 0.9 = 1.17 m^2: 42.74 N s/m
  # per m^2 and 362.4 N s^2/m^2 per m^2, i.e. C_d = 0.707 at rho = 1025), on the front view
  # 0.9 x 1.0 m^2 (surge) and the side view 1.3 x 1.0 m^2 (sway); rotations by strip theory
  # over the box's projections normal to the motion: linear c_l w l^3/12 and quadratic
  # c_q w l^4/32 per projection of width w swept over length l (roll: top and side views; pitch:
  # top and front views; yaw: side and front views).
  linear: [38.46, 55.56, 50.0, 8.00, 10.24, 10.42]        # X_u, Y_v, Z_w, K_p, M_q, N_r
  quadratic: [326.2, 471.1, 424.0, 24.37, 39.30, 39.77]   # X_u|u| ... N_r|r|

# ----------------------------------------------------------------------------- actuators
# (section owned by the actuators module; schema: marine_sim/actuators/config.py)
# SEED: 8 thrusters, over-actuated; thrust = C_t V|V| (p. 71, "neglecting the motor dynamics"),
# i.e. motor model `static`. APPROXIMATION (layout, not from the lecture): 4 vertical thrusters
# at the corners of a 0.9 x 0.6 m rectangle (heave, roll, pitch) and 4 horizontal ones at
# 45 deg in the corners of a 1.0 x 0.7 m rectangle (surge, sway, yaw), all in the plane of the
# CG: rank 6 with 2 spare, and a pure heave force moves ROMEO in heave only (as the lecture's
# single-DOF identification assumes). Vertical "direction" [0, 0, 1]: positive thrust pushes
# DOWN. APPROXIMATION: C_t = 0.26 N/V^2 both ways and 24 V, i.e. about 150 N per thruster
# (max surge about 1.1 m/s, the lecture's u < 1 m/s regime); 25 rev/s at 24 V (reporting only).
# SEED: thrust_efficiency [1, 0.57] of the vertical thrusters: the eta model's upward loss
# (propeller-hull interaction, p. 76-77: "loss of efficiency in the upwards motion is over
# 40 %"). The horizontal thrusters keep 1 (the lecture identified heave only).
thrusters:
  - name: v_fore_port
    position: [0.45, -0.3, 0.0]
    direction: [0, 0, 1]
    thrust_efficiency: &heave_eta [1.0, 0.57]
    motor: &romeo_motor {model: static, thrust_per_volt_squared: 0.26}
    limits: &romeo_limits {speed: 25.0, voltage: 24.0}
  - name: v_fore_starboard
    position: [0.45, 0.3, 0.0]
    direction: [0, 0, 1]
    thrust_efficiency: *heave_eta
    motor: *romeo_motor
    limits: *romeo_limits
  - name: v_aft_port
    position: [-0.45, -0.3, 0.0]
    direction: [0, 0, 1]
    thrust_efficiency: *heave_eta
    motor: *romeo_motor
    limits: *romeo_limits
  - name: v_aft_starboard
    position: [-0.45, 0.3, 0.0]
    direction: [0, 0, 1]
    thrust_efficiency: *heave_eta
    motor: *romeo_motor
    limits: *romeo_limits
  - name: h_fore_port
    position: [0.5, -0.35, 0.0]
    direction: [0.707107, 0.707107, 0]
    motor: *romeo_motor
    limits: *romeo_limits
  - name: h_fore_starboard
    position: [0.5, 0.35, 0.0]
    direction: [0.707107, -0.707107, 0]
    motor: *romeo_motor
    limits: *romeo_limits
  - name: h_aft_port
    position: [-0.5, -0.35, 0.0]
    direction: [0.707107, -0.707107, 0]
    motor: *romeo_motor
    limits: *romeo_limits
  - name: h_aft_starboard
    position: [-0.5, 0.35, 0.0]
    direction: [0.707107, 0.707107, 0]
    motor: *romeo_motor
    limits: *romeo_limits

sensors:
  depth:
    # SEED: depth meter at 10 Hz. APPROXIMATION: 100 Pa (about 1 cm) noise and 10 Pa
    # resolution, a 500 m (5 MPa) pressure sensor of 0.002 % full-scale noise; at the CG.
    position: [0.0, 0.0, 0.0]
    rate: 10
    pressure_noise: 100.0
    pressure_resolution: 10.0
