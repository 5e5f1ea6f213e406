# HippoCampus micro AUV (TU Hamburg, Institute of Mechanics and Ocean Engineering): PX4's own
# reference UUV (airframes 1021_uuv_hippocampus SITL / 60001_uuv_hippocampus), four thrusters
# in an X at the stern, no control surfaces, no heave thruster (it dives by pitching).
#
# Sources:
#  [H15] A. Hackbarth, E. Kreuzer, E. Solowjow, "HippoCampus: A Micro Underwater Vehicle for
#        Swarm Applications", IEEE/RSJ IROS 2015.
#  [D18] D.-A. Duecker, A. Hackbarth, T. Johannink, E. Kreuzer, E. Solowjow, "Micro Underwater
#        Vehicle Hydrobatics: A Submerged Furuta Pendulum", IEEE ICRA 2018.
#  [G]   PX4's Gazebo model of this vehicle, which states its "real values" from [H15, D18]:
#        PX4/PX4-SITL_gazebo-classic models/uuv_hippocampus/uuv_hippocampus.sdf
#        (m 1.47 kg; Ixx 0.002408, Iyy = Izz 0.010717 kg m^2; added mass 1.11, 2.8, 2.8 kg,
#        0.00451, 0.0163, 0.0163 kg m^2; linear damping 5.39, 17.36, 17.36 N s/m,
#        0.00114, 0.007, 0.007 N m s/rad; rotors at x = -0.05 m, |y| = |z| = 0.0481 m, thrust
#        along x; moment constant 0.0024 m; motor time constants 0.0125 up / 0.025 down s).
# APPROXIMATED (marked "ASSUMED" below): the quadratic damping (none in [G]: 0), the metacentric
# height (CG 5 mm below the CB; [G] switches gravity off: weight = buoyancy), the hull height,
# the thruster's thrust coefficient (chosen for ~1 m/s top speed against [G]'s linear surge
# damping: 4 x 1.35 N = 5.4 N = 5.39 N s/m x 1 m/s) and the sensor settings (the project's
# defaults).
#
# Units SI; body frame FRD, origin at the CG. Coefficients are POSITIVE MAGNITUDES.
name: hippocampus
type: submerged
description: HippoCampus micro AUV (TU Hamburg), PX4's reference UUV, 4 thrusters in an X.

rigid_body:
  mass: 1.47                                  # [kg] [G]
  inertia: [0.002408, 0.010717, 0.010717]     # [kg m^2] [G] "real values"
  center_of_gravity: [0.0, 0.0, 0.0]

hydrostatics:
  # neutrally buoyant ([G]: weight and buoyancy equal); displaced volume defaults to the weight
  center_of_buoyancy: [0.0, 0.0, -0.005]      # ASSUMED: CB 5 mm above the CG (small restoring)
  height: 0.14                                # ASSUMED: hull plus thruster span [m]

added_mass: [1.11, 2.8, 2.8, 0.00451, 0.0163, 0.0163]   # X_udot .. N_rdot [G]

damping:
  linear: [5.39, 17.36, 17.36, 0.00114, 0.007, 0.007]  # X_u .. N_r [G]
  quadratic: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]            # ASSUMED: none (not in [G])

# ----------------------------------------------------------------------------- actuators
# Rotor i of [G] = PX4 output MAIN(i+1) = controls[i]; [G]'s Gazebo frame is FLU, here FRD:
#   t1 rotor_0 top-port        (-0.05, -0.0481, -0.0481)
#   t2 rotor_1 top-starboard   (-0.05,  0.0481, -0.0481)
#   t3 rotor_2 bottom-starboard(-0.05,  0.0481,  0.0481)
#   t4 rotor_3 bottom-port     (-0.05, -0.0481,  0.0481)
# All push forward for a positive command (PX4 thrust 0.5 -> 0.2 on all four: reference
# traces). With these positions PX4's uuv_x mixer (docs/sources.md: M1 (-,-,+,+), M2 (+,-,-,+),
# M3 (-,+,-,+), M4 (+,+,+,+) for roll, pitch, yaw, thrust) gives a positive pitch moment (nose
# up, r_z F) and a positive yaw moment (nose to starboard, -r_y F) for positive demands; the
# spin signs are chosen so that its roll column rolls the vehicle positive (our spin
# convention: reaction torque -spin Q d) -- [G] labels rotors 0, 2 ccw and 1, 3 cw.
# Thruster: speed-output ESC (lag motor, [G]'s time constants averaged to 0.02 s), speed limit
# [G] maxRotVelocity 1100 rad/s = 175 rev/s; thrust T = k n|n| with k = 1.35 N / 175^2 =
# 4.41e-5 N/(rev/s)^2 both ways (ASSUMED, see above); shaft torque Q = 0.0024 m x T ([G]).
thrusters:
  - name: t1
    position: [-0.05, -0.0481, -0.0481]
    direction: [1, 0, 0]
    spin: 1
    propeller: &hc_prop
      thrust_coefficient: [4.41e-5, 4.41e-5]
      torque_coefficient: [1.058e-7, 1.058e-7]
      reference_density: 1025.0
    motor: &hc_motor {model: lag, time_constant: 0.02}
    limits: &hc_limits {speed: 175.0}
    esc: &hc_esc {output: speed, pwm_min: 1100, neutral: 1500, pwm_max: 1900}
  - name: t2
    position: [-0.05, 0.0481, -0.0481]
    direction: [1, 0, 0]
    spin: -1
    propeller: *hc_prop
    motor: *hc_motor
    limits: *hc_limits
    esc: *hc_esc
  - name: t3
    position: [-0.05, 0.0481, 0.0481]
    direction: [1, 0, 0]
    spin: 1
    propeller: *hc_prop
    motor: *hc_motor
    limits: *hc_limits
    esc: *hc_esc
  - name: t4
    position: [-0.05, -0.0481, 0.0481]
    direction: [1, 0, 0]
    spin: -1
    propeller: *hc_prop
    motor: *hc_motor
    limits: *hc_limits
    esc: *hc_esc

sensors:
  # No GNSS mast: the receiver sits in the hull (no fix submerged). Origin: TU Hamburg
  # (Harburg), the vehicle's home test basin, an example site [deg WGS-84].
  gnss:
    position: [0.0, 0.0, 0.0]
    origin_latitude: 53.4600
    origin_longitude: 9.9690
    origin_altitude: 0.0
