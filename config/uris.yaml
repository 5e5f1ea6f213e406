# URIS small UUV (University of Girona), as identified in the lecture
# "Marine Systems & Robotics - Unit 02: AUV Modelling", final slides: Table 1 "URIS UUV
# hydrodynamical model coefficients" and the surge/yaw/pitch identification tables
# (seeds/001_dd59cbacf5d01671.txt; transcribed with remarks in reference/vehicles.md §1).
#
# Units SI; body frame FRD with the origin at the centre of gravity (the seed's simplification
# r_G = 0). Coefficients are POSITIVE MAGNITUDES (SNAME derivatives without their minus sign).
name: uris
type: submerged
description: URIS small UUV (Univ. Girona), 4 thrusters, parameters identified in seed 001.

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

# X_udot, Y_vdot = Z_wdot = X_udot, K_pdot = M_qdot, M_qdot, N_rdot  [kg, kg m^2]
# Checked against the identification means: 1/gamma - m = 5.211 (surge), 1/gamma - I = 0.4620
# (pitch), 1.4641 (yaw).
added_mass: [5.2112, 5.2112, 5.2112, 0.46200, 0.46200, 1.46414]

damping:
  # X_u, Y_v = Z_w = X_u, K_p = M_q (see vehicles.md §1.2 note), M_q, N_r [N s/m, N m s/rad];
  # checked against alpha/gamma of the identification means (16.539, 0.5121, 2.4611).
  linear: [16.5387, 16.5387, 16.5387, 0.51213, 0.51213, 2.46106]
  quadratic: [0, 0, 0, 0, 0, 0]     # the seed's final table sets all quadratic terms to zero
