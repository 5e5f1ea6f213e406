# BlueROV2 Heavy (Blue Robotics), 8 T200 thrusters in the vectored-6DOF frame.
# Hull parameters: von Benzon, Sorensen, Uth, Jouffroy, Liniger, Pedersen, "An Open-Source
# Benchmark Simulator: Control of a BlueROV2 Underwater Robot", J. Mar. Sci. Eng. 10 (2022)
# 1898, Table A1 (heavy configuration; identified in a fresh-water pool). Thruster geometry:
# clydemcqueen/bluerov2_gz model, ArduSub AP_Motors6DOF factors (reference/vehicles.md §5).
#
# Units SI; body frame FRD, origin at the centre of gravity. Coefficients are POSITIVE
# MAGNITUDES (SNAME derivatives without their minus sign).
name: bluerov2_heavy
type: submerged
description: BlueROV2 Heavy ROV (8 x T200), hull from von Benzon et al. 2022.

rigid_body:
  mass: 13.5                        # [kg] with the heavy kit and ballast
  inertia: [0.26, 0.23, 0.37]       # I_xx, I_yy, I_zz about the CG [kg m^2]
  center_of_gravity: [0.0, 0.0, 0.0]

hydrostatics:
  # 0.0134 m^3 displaced: 134.7 N of buoyancy in sea water (1025 kg/m^3) against 132.4 N of
  # weight, i.e. about 0.24 kg positive, as Blue Robotics recommends trimming it; in fresh water
  # (1000 kg/m^3) it is 1.0 N heavy.
  displaced_volume: 0.0134          # [m^3]
  center_of_buoyancy: [0.0, 0.0, -0.01]  # CB 1 cm above the CG [m]

# X_udot, Y_vdot, Z_wdot, K_pdot, M_qdot, N_rdot [kg, kg m^2] (von Benzon et al. Table A1)
added_mass: [6.36, 7.12, 18.68, 0.189, 0.135, 0.222]

damping:
  linear: [13.7, 0.0, 33.0, 0.0, 0.8, 0.0]        # X_u, Y_v, Z_w, K_p, M_q, N_r [N s/m, N m s/rad]
  quadratic: [141.0, 217.0, 190.0, 1.19, 0.47, 1.5]  # X_u|u| ... N_r|r| [N s^2/m^2, N m s^2/rad^2]
