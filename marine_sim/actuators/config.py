"""Vehicle-file ``thrusters:`` and ``fins:`` sections -> :class:`ActuatorSet` (validated, SI).

One description per actuator feeds both directions: the kernels (command -> force,
:mod:`marine_sim.actuators.kernel`) and the inverse chain / allocation (wanted force ->
command, :mod:`marine_sim.actuators.inverse`, :mod:`marine_sim.actuators.allocation`).
Body frame FRD (x forward, y starboard, z down), positions relative to the body origin.
Every bad entry raises :class:`~marine_sim.errors.VehicleFileError` naming the file, the dotted
key (``thrusters[2].propeller.diameter``) and the fix.

Schema (``[a, b]`` pairs are ``[forward (n >= 0), reverse (n < 0)]`` unless noted; optional keys
show their default)::

    thrusters:
      - name: port                    # unique among thrusters and fins; [A-Za-z_][A-Za-z0-9_]*
        position: [0.0, -0.2, 0.0]    # r_i [m], FRD
        direction: [1, 0, 0]          # d_i: the way the thruster pushes the vehicle for n > 0;
                                      #   normalised, must not be zero
        spin: 0                       # +1 / -1: propeller turns right-/left-handed about d_i for
                                      #   n > 0; adds the reaction torque -spin*scale*Q*d_i.
                                      #   0 = no reaction torque
        reaction_torque_scale: 1.0    # empirical factor on that torque (PVS REMUS uses 0.1)
        propeller:                    # EITHER the non-dimensional form ...
          diameter: 0.14              #   D [m] > 0
          kt: [0.4566, -0.4174]       #   K_T(J0) = kt[0] + kt[1] J0 for n >= 0, J0 = Va/(n D)
          kt_reverse: [0.4566, 0.0]   #   for n < 0 (default: kt)
          kq: [0.0, 0.0]              #   K_Q(J0), same form (default 0: no shaft torque)
          kq_reverse: <kq>
          wake_fraction: 0.0          #   w in [0, 1): Va = (1 - w) * (flow speed along d_i)
          thrust_deduction: 0.0       #   t in [0, 1): force on the hull = (1 - t) T
        propeller:                    # ... OR the dimensional (bilinear, Indiveri 2004 p. 34) form
          thrust_coefficient: [0.0146, 0.0116]  # T_n|n| [N/(rev/s)^2] > 0 (scalar = both)
          advance_coefficient: [0, 0] #   T_|n|Va [N/((rev/s)(m/s))]: T = T_n|n| n|n| - T_|n|Va |n| Va
          torque_coefficient: [0, 0]  #   Q_n|n| [N m/(rev/s)^2]
          torque_advance_coefficient: [0, 0]  # Q_|n|Va
          reference_density: 1025.0   #   rho [kg/m^3] the coefficients hold at; forces scale
                                      #   with rho / reference_density
          wake_fraction: 0.0
          thrust_deduction: 0.0
        motor:
          model: lag                  # dc | lag | static
          # dc:  J 2pi n' = K i - b 2pi n - Q(n, Va), i = (V - K 2pi n)/R (limited to +-current)
          resistance: 0.47            #   R [ohm] > 0
          motor_constant: 0.0127      #   K [V s/rad] = [N m/A] (back-EMF = torque constant) > 0
          inertia: 5.0e-5             #   J [kg m^2] > 0 (rotor + propeller + entrained water)
          friction: 0.0               #   b [N m s/rad] >= 0
          time_constant: 0.05         #   [s]: lag: the lag (required); dc: speed loop in rpm
                                      #   mode; all: how the reported n follows in thrust mode
          speed_per_volt: <n_max/V_max>  # lag: kv [rev/s/V] (scalar or pair), enables voltage
          # static: thrust = C_t V|V| (no propeller section; n = kv V, kv = n_max / V_max)
          thrust_per_volt_squared: [C_t, C_t_reverse]   # [N/V^2] > 0
        limits:
          speed: 50.0                 # n_max [rev/s] > 0 (required; scalar or [fwd, rev])
          voltage: 16.0               # V_max [V] (required for voltage/pwm/normalized with
                                      #   dc or static)
          current: 25.0               # i_max [A] (dc; default unlimited)
        dead_zone: 0.0                # [V]: |V| <= dz gives 0, above it V - dz sign(V)
        esc:                          # PWM mode (ArduSub-style; Blue Robotics Basic ESC)
          pwm_min: 1100               # [us]
          pwm_max: 1900
          neutral: 1500
          deadband: 0                 # [us] each side of neutral with no output
          output: voltage             # voltage: u V_supply into the motor | speed: u n_max
                                      #   (default voltage when the motor takes a voltage)
          supply_voltage: <limits.voltage>   # [V]
        allocation_weight: 1.0        # > 0; larger = used less by the allocator
        thrust_efficiency: [1.0, 1.0] # [eta+, eta-] in (0, 1] (scalar = both): the share of the
                                      #   propeller thrust the hull receives for thrust along
                                      #   direction (eta+) and against it (eta-), e.g. the
                                      #   propeller-hull interaction of Indiveri 2004 pp. 75-77
                                      #   (ROMEO: eta = 0.57 upward). Force on the hull =
                                      #   (1 - t) eta T; forward, steady state, inverse and
                                      #   allocation all use it
        advance_speed: water          # water: Va from the velocity through the water at the
                                      #   thruster | over_ground: (1 - w) |(u, v, w)| over
                                      #   ground (PVS REMUS; pvs_compatibility sets it)
    fins:
      - name: rudder
        position: [-0.8, 0, 0]        # centre of pressure [m], FRD
        axis: [0, 0, -1]              # rotation axis (unit); positive deflection turns the
                                      #   trailing edge right-handed about it (here: up axis,
                                      #   trailing edge to starboard, vehicle turns starboard)
        chord: [-1, 0, 0]             # leading -> trailing edge at zero deflection (default
                                      #   [-1, 0, 0]); must be perpendicular to axis
        area: 0.0133                  # S [m^2] > 0
        cl_alpha: 0.5                 # C_L_alpha [1/rad] > 0
        stall_angle: 0.35             # [rad], 0 < stall <= pi/4 (C_L linear up to it)
        cd0: 0.0                      # C_D0 >= 0
        induced_drag: 0.0             # k >= 0: C_D = C_D0 + k C_L^2 (k = 1/(pi e AR))
        max_deflection: 0.2618        # [rad] > 0
        max_rate: 2.0                 # [rad/s] > 0
        time_constant: 0.1            # servo [s] > 0
        lift_angle: effective         # effective (local angle of attack) | deflection (PVS)
        flow_at: fin                  # fin: the flow at the fin (omega x r included) |
                                      #   origin: the body origin's flow (PVS)

The advance speed uses the velocity relative to the water at the thruster (current and body
rotation included); force and moment columns of B are [d_i; r_i x d_i] (Unit 02 "Thruster
Configuration Matrix").
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from marine_sim import schema
from marine_sim.actuators import layout
from marine_sim.actuators.modes import MODE_CODES, MODES


@dataclass(frozen=True)
class ActuatorSet:
    """Thrusters and fins of one vehicle (SI, FRD).

    ``thrusters`` / ``fins``: the typed parts (:mod:`marine_sim.actuators.parts`);
    thr_table (m, THRUSTER_LAYOUT.size) and fin_table (k, FIN_LAYOUT.size): the kernels'
    inputs computed from them (:mod:`marine_sim.actuators.layout`); ``source`` names the file.
    """

    thruster_names: tuple = ()
    fin_names: tuple = ()
    thr_table: np.ndarray = field(default_factory=lambda: layout.thruster_table(()))
    fin_table: np.ndarray = field(default_factory=lambda: layout.fin_table(()))
    thrusters: tuple = ()
    fins: tuple = ()
    source: str = ""
    default_mode: str = "thrust"

    @property
    def n_thrusters(self) -> int:
        return len(self.thruster_names)

    @property
    def n_fins(self) -> int:
        return len(self.fin_names)

    def mode_code(self, mode: str) -> int:
        """Kernel code of ``mode`` (a name of :mod:`marine_sim.actuators.modes`); ValueError
        if unknown or if a thruster of this vehicle has no model for it."""
        if mode not in MODE_CODES:
            raise ValueError(f"unknown thruster command mode {mode!r}"
                             f"{schema.closest(str(mode), MODES)}; use one of {', '.join(MODES)}")
        for t in self.thrusters:
            if mode not in t.modes:
                raise ValueError(f"{self.source}: thruster `{t.name}` has no model for mode "
                                 f"{mode!r} (it accepts {', '.join(t.modes)}); add "
                                 + ("limits.voltage (and a dc motor or speed_per_volt)"
                                    if mode in ("voltage", "pwm", "normalized")
                                    else "the missing section"))
        return MODE_CODES[mode]

    def modes_array(self, mode: str) -> np.ndarray:
        return np.full(self.n_thrusters, self.mode_code(mode), dtype=np.int64)

    @property
    def configuration_matrix(self) -> np.ndarray:
        """B (6 x m): column i = [d_i; r_i x d_i] plus, where ``spin`` is set, the propeller
        reaction torque per newton at bollard, -spin*scale*(Q/((1-t)T)) d_i (forward branch);
        tau = B T with T the forces on the hull (Unit 02 "Thruster Configuration Matrix")."""
        return configuration_matrix(self.thrusters)

    @property
    def rank(self) -> int:
        b = self.configuration_matrix
        return int(np.linalg.matrix_rank(b)) if b.size else 0

    @property
    def condition_number(self) -> float:
        """sigma_max / sigma_min over the non-zero singular values of B (inf if B is empty)."""
        b = self.configuration_matrix
        if not b.size:
            return math.inf
        s = np.linalg.svd(b, compute_uv=False)
        s = s[s > 1e-12 * s[0]]
        return float(s[0] / s[-1])


def configuration_matrix(thrusters) -> np.ndarray:
    """B (6 x m) of a sequence of :class:`~marine_sim.actuators.parts.Thruster` (see
    :attr:`ActuatorSet.configuration_matrix`)."""
    b = np.zeros((6, len(thrusters)))
    for i, t in enumerate(thrusters):
        b[:, i] = t.configuration_column()
    return b


def parse_actuators(raw, source: str) -> ActuatorSet:
    """Validate the ``thrusters:`` and ``fins:`` lists of a parsed vehicle YAML mapping into
    typed parts (:mod:`marine_sim.actuators.parse`) and compute the kernels' tables from them
    (:mod:`marine_sim.actuators.layout`); an empty set when neither is present."""
    from marine_sim.actuators.parse import parse_parts

    thrusters, fins = parse_parts(raw, str(source))
    return ActuatorSet(thruster_names=tuple(t.name for t in thrusters),
                       fin_names=tuple(f.name for f in fins),
                       thr_table=layout.thruster_table(thrusters),
                       fin_table=layout.fin_table(fins),
                       thrusters=tuple(thrusters), fins=tuple(fins), source=str(source))
