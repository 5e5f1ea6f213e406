# REMUS 100 torpedo AUV as modelled in Fossen's Python Vehicle Simulator (PVS,
# cybergalactic/PythonVehicleSimulator @ c717e07, vehicles/remus100.py; transcribed in
# reference/vehicles.md §2): a 1.6 m x 0.19 m prolate spheroid with Lamb's added mass,
# time-constant linear damping faded with speed, Hoerner cross-flow drag and hull lift/drag as
# a low-aspect-ratio wing. Same parameters and terms as PVS, with these deliberate differences
# (PVS quirks, reference/vehicles.md §4):
#  - C_RB uses nu and C_A uses nu_r (PVS uses nu_r in both);
#  - cross-flow drag integrates over exactly L (PVS: 21 strips of L/20 = 1.05 L);
#  - one water density for every term (the simulator's environment; PVS: 1026 here);
#  - propeller advance speed from the speed through the water (thrusters section).
# Kept from PVS on purpose: mass 31.03 kg from the spheroid formula (PVS-compatible; MSS uses
# 31.9 kg), the zeroed Munk-moment/pitch entries of C_A (PVS tuned its damping with them
# zeroed; delete `added_mass_coriolis` to restore the full ideal-fluid C_A), the exp(-3 U_r)
# fade of surge and sway linear damping.
#
# Units SI; body frame FRD, origin at the centre of buoyancy (CO). Coefficients are POSITIVE
# MAGNITUDES (SNAME derivatives without their minus sign).
name: remus100
type: submerged
description: REMUS 100 AUV (PVS model of Fossen), propeller, rudder and stern planes.

rigid_body:
  mass: 31.029                      # (4/3) pi rho a b^2 with rho = 1026, a = 0.8, b = 0.095 [kg]
  inertia: [0.11202, 4.02777, 4.02777]   # (2/5) m b^2, (1/5) m (a^2 + b^2) about the CG [kg m^2]
  center_of_gravity: [0.0, 0.0, 0.02]    # CG 2 cm below the CB [m]

hydrostatics:
  # W = B (neutrally buoyant): weight m g, buoyancy defaults to the weight
  center_of_buoyancy: [0.0, 0.0, 0.0]

# Lamb's k-factors of the spheroid (k1 = 0.027036, k2 = 0.948702, k' = 0.850647):
# m k1, m k2, m k2, 0.3 I_x, k' I_y, k' I_y  [kg, kg m^2]
added_mass: [0.83891, 29.4376, 29.4376, 0.033605, 3.42621, 3.42621]

added_mass_coriolis:
  # PVS zeroes these entries of C_A (1-based row, column): the Munk yaw moment and pitch terms
  zeroed_entries: [[5, 1], [1, 5], [5, 3], [3, 5], [6, 1], [1, 6], [6, 2], [2, 6]]

damping:
  # M11/T_surge, M22/T_sway, M33/T_heave (T = 20 s), 2 zeta_roll w_roll M44 (zeta 0.3),
  # 2 zeta_pitch w_pitch M55 (zeta 0.8), M66/T_yaw (T = 1 s)  [N s/m, N m s/rad]
  linear: [1.59342, 3.02335, 3.02335, 0.58852, 10.7873, 7.45398]
  quadratic: [0, 0, 0, 0, 0, 0]
  speed_schedule: [3.0, 3.0, 0, 0, 0, 0]   # D11, D22 scaled by exp(-3 U_r) [s/m]

cross_flow_drag:                    # sway/yaw strip theory (PVS crossFlowDrag(L, D, D))
  length: 1.6
  draft: 0.19                       # section height = hull diameter [m]
  # Hoerner's curve at B/2T = 0.5, as PVS; it sits on the curve's steep part (MSS issue #74),
  # so the value is given explicitly rather than recomputed from a beam.
  drag_coefficient: 1.19773
  strips: 20

lift_drag:                          # hull as a low-aspect-ratio wing (PVS forceLiftDrag)
  span: 0.19                        # b = hull diameter [m]
  area: 0.2128                      # S = 0.7 L D [m^2]
  cd0: 0.05596                      # C_d pi b^2 / S with C_d = 0.42 (Allen et al. 2000)
  oswald: 0.7                       # lift slope from pi AR / (1 + sqrt(1 + (AR/2)^2)) = 0.266
