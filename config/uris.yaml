# URIS small UUV (University of Girona), as identified in the lecture
# "Marine Systems & Robotics - Unit 02: AUV Modelling", final slides: Table 1 "URIS UUV
# hydrodynamical model coefficients" and the surge/yaw/pitch identification tables
# ("Unit 02" of docs/sources.md).
#
# Units SI; body frame FRD with the origin at the centre of gravity (the lecture's simplification
# r_G = 0). Coefficients are POSITIVE MAGNITUDES (SNAME derivatives without their minus sign).
name: uris
type: submerged
description: URIS small UUV (Univ. Girona), 4 thrusters, parameters identified in its lecture notes.

rigid_body:
  mass: 30.0                        # m [kg]
  inertia: [0.3468, 0.3468, 0.3468] # I_xx, I_yy, I_zz about the CG [kg m^2]; products negligible
  center_of_gravity: [0.0, 0.0, 0.0]

hydrostatics:
  weight: 294.1995                  # W [N] (= m g with g = 9.80665)
  # B is illegible in the extraction ("5 [N]"); the identification assumes W = B, so the file
  # makes URIS neutrally buoyant.
  buoyancy: 294.1995
  center_of_buoyancy: [0.0, 0.0, -0.03]  # x_B, y_B, z_B [m]: CB 3 cm above the CG
  # hull height: OUR ASSUMPTION (not in the lecture), URIS's near-spherical hull is about
  # 0.35 m across; it gives the vehicle a free surface so it never flies out of the water
  height: 0.35

# X_udot, Y_vdot = Z_wdot = X_udot, K_pdot = M_qdot, M_qdot, N_rdot  [kg, kg m^2]
# Checked against the identification means: 1/gamma - m = 5.211 (surge), 1/gamma - I = 0.4620
# (pitch), 1.4641 (yaw).
added_mass: [5.2112, 5.2112, 5.2112, 0.46200, 0.46200, 1.46414]

damping:
  # X_u, Y_v = Z_w = X_u, K_p = M_q (the source's K_p row is garbled; the pitch identification
  # gives exactly M_q = 0.51213, its value), M_q, N_r [N s/m, N m s/rad];
  # checked against alpha/gamma of the identification means (16.539, 0.5121, 2.4611).
  linear: [16.5387, 16.5387, 16.5387, 0.51213, 0.51213, 2.46106]
  quadratic: [0, 0, 0, 0, 0, 0]     # the lecture's final table sets all quadratic terms to zero

# ----------------------------------------------------------------------------- actuators
# (section owned by the actuators module; schema: marine_sim/actuators/config.py)
# Layout: Unit 02's "Control Actuators" table: T1, T2 horizontal
# along +x (surge, yaw), T3, T4 vertical along -z (positive thrust pushes UP; heave, pitch).
# The source stars the lever arms ("X"); the values below are OUR CHOICE for a 0.6-0.8 m
# vehicle (0.25 m from the centre), not data. The T3/T4 x sign is illegible: T3 forward, T4 aft.
# Thrust T = T_n|n| n|n| (the notes' table, N/rpm^2, converted x 3600 to N/(rev/s)^2). The four
# coefficients are read as forward/reverse pairs: horizontal 1.43e-5 / 1.48e-5, vertical
# 1.29e-5 / 1.25e-5 N/rpm^2 (only the first label, "T_n|n|,f", is legible: unverified).
# Motor: first-order lag, 0.1 s, and 20 rev/s (1200 rpm) speed limit: ASSUMED (not in the
# source); no voltage data, so the URIS thrusters take thrust and rpm commands only.
thrusters:
  - name: t1_port
    position: [0.0, -0.25, 0.0]
    direction: [1, 0, 0]
    propeller: {thrust_coefficient: [0.05148, 0.05328], reference_density: 1025.0}
    motor: {model: lag, time_constant: 0.1}
    limits: {speed: 20.0}
  - name: t2_starboard
    position: [0.0, 0.25, 0.0]
    direction: [1, 0, 0]
    propeller: {thrust_coefficient: [0.05148, 0.05328], reference_density: 1025.0}
    motor: {model: lag, time_constant: 0.1}
    limits: {speed: 20.0}
  - name: t3_fore
    position: [0.25, 0.0, 0.0]
    direction: [0, 0, -1]
    propeller: {thrust_coefficient: [0.04644, 0.04500], reference_density: 1025.0}
    motor: {model: lag, time_constant: 0.1}
    limits: {speed: 20.0}
  - name: t4_aft
    position: [-0.25, 0.0, 0.0]
    direction: [0, 0, -1]
    propeller: {thrust_coefficient: [0.04644, 0.04500], reference_density: 1025.0}
    motor: {model: lag, time_constant: 0.1}
    limits: {speed: 20.0}
