# REMUS 100 torpedo AUV as modelled in Fossen's Python Vehicle Simulator (PVS,
# cybergalactic/PythonVehicleSimulator @ c717e07, vehicles/remus100.py; docs/sources.md):
# a 1.6 m x 0.19 m prolate spheroid with Lamb's added mass,
# time-constant linear damping faded with speed, Hoerner cross-flow drag and hull lift/drag as
# a low-aspect-ratio wing. Same parameters and terms as PVS, with these deliberate differences
# (PVS quirks, docs/sources.md):
#  - C_RB uses nu and C_A uses nu_r (PVS uses nu_r in both);
#  - cross-flow drag integrates over exactly L (PVS: 21 strips of L/20 = 1.05 L);
#  - one water density for every term (the simulator's environment; PVS: 1026 here);
#  - propeller advance speed from the speed through the water (thrusters section);
#  - THE LARGEST: the fins take their lift from the effective angle of attack of the local
#    flow (sideslip and body rotation at the fin), PVS from the deflection alone. In a turn
#    the sideslip at the tail opposes the rudder, which about halves the turn rate at a given
#    rudder angle. `lift_angle: deflection` on both fins takes PVS's lift angle; the fin's
#    flow speed stays the local one (body rotation included; PVS: sqrt(u_r^2 + v_r^2) at the
#    origin, about 0.3 % apart in a 0.2 rad/s turn), and the differences above remain.
#  Each of these PVS choices can be switched on by a `pvs_compatibility:` section (docs/vehicles.md);
#  with all of them this file follows PVS's REMUS within millimetres over 200 s.
# Kept from PVS on purpose: mass 31.03 kg from the spheroid formula (PVS-compatible; MSS uses
# 31.9 kg), the zeroed Munk-moment/pitch entries of C_A (PVS tuned its damping with them
# zeroed; with the full ideal-fluid C_A, i.e. without `added_mass_coriolis`, the unstable
# Munk moment of this hull tumbles the vehicle within about 10 s: keep the section), the
# exp(-3 U_r) fade of surge and sway linear damping.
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
  height: 0.19                      # hull diameter: buoyancy fades when it breaks the surface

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

# ----------------------------------------------------------------------------- actuators
# (section owned by the actuators module; schema: marine_sim/actuators/config.py)
# Propeller: PVS remus100.py:285-319: D = 0.14 m, Wageningen
# B3-71.8, P/D = 1: K_T(0) = 0.4566, K_T(J_max) = 0.1798, K_Q(0) = 0.0700, K_Q(J_max) = 0.0312,
# J_max = 0.6632, so K_T = 0.4566 - 0.41737 J0 and K_Q = 0.0700 - 0.058504 J0 for n > 0; for
# n <= 0 PVS keeps only the J0 = 0 terms. Wake fraction 0.056 (V_a = 0.944 U), thrust
# deduction 0.1. Va uses the speed THROUGH THE WATER (PVS uses speed over ground: quirk 7,
# not copied). Roll reaction torque: PVS applies +K_prop/10 (remus100.py; kept as the named
# reaction_torque_scale 0.1; spin -1 gives that sign). Lag T_n = 1.0 s (remus100.py:129),
# n_max = 1525 rpm = 25.4167 rev/s. The position on the x axis is our choice (tail cone).
thrusters:
  - name: propeller
    position: [-0.8, 0.0, 0.0]
    direction: [1, 0, 0]
    spin: -1
    reaction_torque_scale: 0.1
    propeller:
      diameter: 0.14
      kt: [0.4566, -0.41737]
      kt_reverse: [0.4566, 0.0]
      kq: [0.0700, -0.058504]
      kq_reverse: [0.0700, 0.0]
      wake_fraction: 0.056
      thrust_deduction: 0.1
    motor: {model: lag, time_constant: 1.0}
    limits: {speed: 25.4167}
    # Our choice, not PVS's (PVS commands the propeller speed in rpm directly): a speed-output
    # ESC on a standard 1100 / 1500 / 1900 us servo pulse, so that autopilot links can drive
    # the propeller with pwm or normalized commands (commanded speed = u n_max, u in [-1, 1]).
    esc: {output: speed, pwm_min: 1100, neutral: 1500, pwm_max: 1900}

# Fins: PVS remus100.py:190-200, 359-380: rudder and stern planes, each A = 2 S_fin =
# 0.0133 m^2 (two blades), at x = -a = -0.8 m; C_L_delta 0.5 (rudder) and 0.7 (stern planes);
# +-15 deg; servo T_delta = 0.1 s. PVS's drag X = -1/2 rho U^2 A C_L delta^2 is reproduced in
# straight flow by induced_drag = 1 / C_L_alpha (C_D = k C_L^2 = C_L_alpha delta^2).
# Conventions as PVS: positive rudder turns to starboard (axis up, trailing edge to
# starboard); positive stern plane pitches the nose down (axis starboard, trailing edge down).
# Not in PVS (our choice): stall at 0.4 rad (lift linear up to it) and a 2 rad/s rate limit
# (does not bind for 5 deg steps with the 0.1 s servo), and lift from the effective angle of
# attack (`lift_angle: effective`, the default; `deflection` is PVS's).
fins:
  - name: rudder
    position: [-0.8, 0.0, 0.0]
    axis: [0, 0, -1]
    chord: [-1, 0, 0]
    area: 0.0133
    cl_alpha: 0.5
    stall_angle: 0.4
    cd0: 0.0
    induced_drag: 2.0
    max_deflection: 0.261799
    max_rate: 2.0
    time_constant: 0.1
  - name: stern_plane
    position: [-0.8, 0.0, 0.0]
    axis: [0, 1, 0]
    chord: [-1, 0, 0]
    area: 0.0133
    cl_alpha: 0.7
    stall_angle: 0.4
    cd0: 0.0
    induced_drag: 1.428571
    max_deflection: 0.261799
    max_rate: 2.0
    time_constant: 0.1

# Navigation sensors (imu, depth, odometry: the built-in defaults of marine_sim/sensors/config.py).
# Mounts in body FRD [m] relative to the CB origin (hull 1.6 m x 0.19 m).
sensors:
  dvl:
    # REMUS 100 carries a Teledyne RDI 1200 kHz DVL (up/down-looking ADCP-DVL in the nose
    # section, Kongsberg REMUS 100 datasheet); RDI Workhorse Navigator 1200 kHz: 30 deg Janus
    # beams, bottom track 0.5-30 m altitude. Down-looking, forward of the CB, on the keel line.
    position: [0.35, 0.0, 0.07]
    rate: 5
    beam_angle: 0.523599             # 30 deg [rad]
    beam_azimuth: 0.785398           # RDI beams at 45 deg to the forward axis
    beam_velocity_noise: 0.003       # [m/s] per beam; assumed (RDI: +-0.2 % +-1 mm/s long-term)
    beam_range_noise: 0.02           # [m] per beam; assumed
    min_altitude: 0.5
    max_altitude: 30.0
  altimeter:
    # The real REMUS 100 takes altitude from its DVL; here an independent down-looking echo
    # sounder with Blue Robotics Ping2 figures (100 m, 25 deg beam, 0.5 % of range).
    position: [0.25, 0.0, 0.08]
    orientation: [0.0, -1.570796, 0.0]
    rate: 10
    min_range: 0.5
    max_range: 100.0
    field_of_view: 0.436332
    range_noise: 0.01
    range_noise_fraction: 0.005
  magnetometer:
    # Fluxgate/MEMS compass in the forward electronics (REMUS 100: PNI TCM-class 3-axis
    # compass), far from the motor; noise 0.1 uT assumed. Earth field: WMM-2025 at the origin
    # below, epoch 2025.5 (pygeomag 1.1.0): F 50779 nT, I 65.539 deg, D -13.998 deg.
    position: [0.45, 0.0, 0.0]
    rate: 50
    intensity: 50.779e-6             # [T]
    inclination: 1.143878            # [rad]
    declination: -0.244316           # [rad]
    noise: 0.1e-6                    # [T]
  gnss:
    # GPS antenna in the top-side antenna mast (u-blox M8-class figures: 2.5 m CEP, 0.05 m/s);
    # 0.15 m above the axis, so it clears the water only when the AUV floats at the surface.
    position: [-0.30, 0.0, -0.15]
    rate: 5
    origin_latitude: 41.5240         # NED origin: Woods Hole harbour, MA (REMUS's home, WHOI)
    origin_longitude: -70.6710
    origin_altitude: 0.0
    horizontal_noise: 2.12
    vertical_noise: 3.2              # assumed 1.5 x horizontal
    velocity_noise: 0.05
