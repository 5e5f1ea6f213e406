"""Vehicle hull parameters as plain, immutable data, and their packing for the kernels.

``HullParams`` holds what a vehicle file says (SI, FRD body frame, positive magnitudes);
``pack_hull`` turns it plus an :class:`Environment` into the flat float64 arrays that the
compiled dynamics read: :data:`HULL_LAYOUT` and :data:`ENVIRONMENT_LAYOUT` declare them as
named fields, the HV_* / EV_* offsets :mod:`marine_sim.core.dynamics` indexes with are computed
from those (as :mod:`marine_sim.actuators.layout` does for the actuator tables).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from marine_sim.actuators.layout import TableLayout
from marine_sim.core.environment import Environment
from marine_sim.core.rigid_body import rigid_body_mass_matrix
from marine_sim.core.waves import ForceRao, WaveBox
from marine_sim.core.wind import WindLoads


@dataclass(frozen=True)
class CrossFlowDrag:
    """Strip-theory cross-flow drag in sway/yaw: hull length [m], section height ("draft") [m],
    2-D drag coefficient [-] (Hoerner's curve when the file gives a beam instead)."""

    length: float
    draft: float
    drag_coefficient: float
    strips: int = 20


@dataclass(frozen=True)
class HullLiftDrag:
    """Hull lift and drag as a low-aspect-ratio wing: span b [m], planform area S [m^2],
    zero-lift drag C_D0 [-], lift slope C_L_alpha [1/rad], Oswald efficiency e [-]."""

    span: float
    area: float
    cd0: float
    lift_slope: float
    oswald: float = 0.7


@dataclass(frozen=True)
class PvsCompatibility:
    """The hull-side choices of Fossen's PythonVehicleSimulator (PVS) a vehicle file may switch
    on one by one (``pvs_compatibility:``; PVS quirks of docs/sources.md); all off by default, the
    physically better model. cross_flow_end_strips: the cross-flow sum over strips + 1 points
    from -L/2 to +L/2, each L/strips wide (PVS: 21 x L/20 = 1.05 L; quirk 9);
    rigid_body_coriolis_relative: C_RB(nu_r) nu_r and M_RB nu_r_dot, as PVS's REMUS (quirk 8);
    drag_density [kg/m^3]: the water density of the cross-flow and hull lift/drag terms (PVS:
    1026 in gnc.py whatever the vehicle's; quirk 10), None = the environment's;
    restoring_angles_linear: a surface craft's restoring G (z, roll, pitch) linear in the
    angles, as PVS's G eta (ours: sin(roll), sin(pitch)); payload_mass [kg] at
    payload_position [m, FRD]: PVS's Otter adds the payload's weight m_p g (rotated into the
    body, with its moment r_p x f) as an extra force on a hull whose hydrostatics already
    balance at z = 0 (quirk 14: it trims bow-down and creeps forward); 0 = none."""

    cross_flow_end_strips: bool = False
    rigid_body_coriolis_relative: bool = False
    drag_density: float | None = None
    restoring_angles_linear: bool = False
    payload_mass: float = 0.0
    payload_position: tuple = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class SurfaceHydrostatics:
    """Waterplane area A_wp [m^2], metacentric heights GM_T, GM_L [m] and the longitudinal
    position of the centre of flotation x_f [m, FRD] of a surface craft at its equilibrium draft."""

    waterplane_area: float
    gm_t: float
    gm_l: float
    center_of_flotation_x: float = 0.0


@dataclass(frozen=True)
class HullParams:
    """Everything about the hull the dynamics need. Arrays are read-only.

    mass [kg]; inertia (3x3, about the CG) [kg m^2]; center_of_gravity, center_of_buoyancy
    (3, FRD, relative to the body origin) [m]; weight, buoyancy [N] (None: from mass and
    gravity / buoyancy = weight); added_mass (6x6, symmetric) [kg, kg m, kg m^2];
    linear_damping (6x6), quadratic_damping (6x6, applied as D_q[i,j] |nu_j| nu_j);
    damping_speed_schedule (6,) decay rates k_i [s/m]: linear row i scaled by exp(-k_i U_r).
    height [m] (submerged vehicles, optional): vertical extent of the hull; when given, the
    buoyancy fades linearly as the centre of buoyancy rises through the surface from h/2 below
    it to h/2 above it, so a positively buoyant vehicle floats at the surface instead of rising
    on through it. None: always fully submerged (no free surface).
    """

    mass: float
    inertia: np.ndarray
    center_of_gravity: np.ndarray
    center_of_buoyancy: np.ndarray
    weight: float | None
    buoyancy: float | None
    displaced_volume: float | None
    added_mass: np.ndarray
    linear_damping: np.ndarray
    quadratic_damping: np.ndarray
    damping_speed_schedule: np.ndarray
    added_mass_coriolis_mask: np.ndarray
    surface: SurfaceHydrostatics | None = None
    height: float | None = None
    cross_flow: CrossFlowDrag | None = None
    lift_drag: HullLiftDrag | None = None
    pvs: PvsCompatibility = PvsCompatibility()
    wind_loads: WindLoads | None = None
    wave_box: WaveBox | None = None
    force_rao: ForceRao | None = None

    @property
    def rigid_body_mass(self) -> np.ndarray:
        """M_RB (6x6) about the body origin."""
        return rigid_body_mass_matrix(self.mass, self.center_of_gravity, self.inertia)

    @property
    def mass_matrix(self) -> np.ndarray:
        """M = M_RB + M_A (6x6)."""
        return self.rigid_body_mass + self.added_mass

    def weight_and_buoyancy(self, gravity: float, rho: float) -> tuple[float, float]:
        """(W, B) [N]: W = m g unless given; B given, or rho g V, or = W (neutral)."""
        w = self.mass * gravity if self.weight is None else self.weight
        if self.buoyancy is not None:
            b = self.buoyancy
        elif self.displaced_volume is not None:
            b = rho * gravity * self.displaced_volume
        else:
            b = w
        return w, b


# The packed hull vector and environment vector, declared as (name, width) fields; the HV_* and
# EV_* offsets the compiled dynamics index with are computed from them (numba reads the
# module-level ints as constants), and pack_hull / pack_environment fill them by name.
HULL_LAYOUT = TableLayout((
    ("weight", 1), ("buoyancy", 1), ("center_of_gravity", 3), ("center_of_buoyancy", 3),
    ("surface", 1),
    ("cross_flow", 1), ("cross_flow_length", 1), ("cross_flow_draft", 1),
    ("cross_flow_cd", 1), ("cross_flow_strips", 1),
    ("lift_drag", 1), ("lift_drag_span", 1), ("lift_drag_area", 1), ("lift_drag_cd0", 1),
    ("lift_drag_cla", 1), ("lift_drag_oswald", 1),
    ("damping_schedule", 6), ("masked_coriolis", 1), ("height", 1),
    # PvsCompatibility
    ("cross_flow_end_strips", 1), ("crb_relative", 1), ("drag_density", 1),
    ("restoring_linear", 1), ("payload_mass", 1), ("payload_position", 3),
    # waves: the displaced mass rho V of the Froude-Krylov force of the fluid's acceleration
    # and whether its vertical part counts (submerged; a surface craft's is in the excitation)
    ("displaced_mass", 1), ("froude_krylov_vertical", 1),
))
_H = HULL_LAYOUT.offset
HV_WEIGHT, HV_BUOYANCY, HV_RG, HV_RB = (_H("weight"), _H("buoyancy"), _H("center_of_gravity"),
                                        _H("center_of_buoyancy"))
HV_SURFACE, HV_CF, HV_CF_LENGTH = _H("surface"), _H("cross_flow"), _H("cross_flow_length")
HV_CF_DRAFT, HV_CF_CD, HV_CF_STRIPS = (_H("cross_flow_draft"), _H("cross_flow_cd"),
                                       _H("cross_flow_strips"))
HV_LD, HV_LD_SPAN, HV_LD_AREA = _H("lift_drag"), _H("lift_drag_span"), _H("lift_drag_area")
HV_LD_CD0, HV_LD_CLA, HV_LD_E = _H("lift_drag_cd0"), _H("lift_drag_cla"), _H("lift_drag_oswald")
HV_SCHEDULE, HV_MASKED, HV_HEIGHT = _H("damping_schedule"), _H("masked_coriolis"), _H("height")
HV_CF_ENDS, HV_CRB_RELATIVE = _H("cross_flow_end_strips"), _H("crb_relative")
HV_DRAG_RHO, HV_RESTORE_LINEAR = _H("drag_density"), _H("restoring_linear")
HV_PAYLOAD_M, HV_PAYLOAD_R = _H("payload_mass"), _H("payload_position")
HV_DISPLACED_MASS, HV_FK_VERTICAL = _H("displaced_mass"), _H("froude_krylov_vertical")
HV_SIZE = HULL_LAYOUT.size

# sea ... wind_wrench: what :mod:`marine_sim.core.sea` evaluates at the vehicle (held over one
# update period): the flag (1: waves or wind present), the water's acceleration at the vehicle (NED), the wave excitation
# and the wind wrench (body FRD).
ENVIRONMENT_LAYOUT = TableLayout((("water_density", 1), ("gravity", 1), ("current", 3),
                                  ("disturbance", 6), ("sea", 1), ("fluid_acceleration", 3),
                                  ("wave_wrench", 6), ("wind_wrench", 6)))
_E = ENVIRONMENT_LAYOUT.offset
EV_RHO, EV_G, EV_CURRENT = _E("water_density"), _E("gravity"), _E("current")
EV_DISTURBANCE, EV_SIZE = _E("disturbance"), ENVIRONMENT_LAYOUT.size
EV_SEA, EV_FLUID_ACC = _E("sea"), _E("fluid_acceleration")
EV_WAVE_WRENCH, EV_WIND_WRENCH = _E("wave_wrench"), _E("wind_wrench")

# indices into the stacked matrices
MAT_MINV, MAT_MRB, MAT_MA, MAT_DLIN, MAT_DQUAD, MAT_G, MAT_MASK, MAT_COUNT = range(8)


def surface_restoring_matrix(hull: HullParams, rho: float, gravity: float) -> np.ndarray:
    """G (6x6) about the body origin (Fossen 2011 eq. 4.26 with a centre of flotation at x_f)."""
    g = np.zeros((6, 6))
    s = hull.surface
    if s is None:
        return g
    volume = hull.weight_and_buoyancy(gravity, rho)[0] / (rho * gravity)
    g33 = rho * gravity * s.waterplane_area
    xf = s.center_of_flotation_x
    g[2, 2] = g33
    g[3, 3] = rho * gravity * volume * s.gm_t
    g[4, 4] = rho * gravity * volume * s.gm_l + g33 * xf * xf
    g[2, 4] = g[4, 2] = -g33 * xf
    return g


def pack_hull(hull: HullParams, env: Environment) -> tuple[np.ndarray, np.ndarray]:
    """(mats (MAT_COUNT, 6, 6), hull_vector (HV_SIZE,)) for the compiled dynamics."""
    mats = np.zeros((MAT_COUNT, 6, 6))
    m = hull.mass_matrix
    mats[MAT_MINV] = np.linalg.inv(m)
    mats[MAT_MRB] = hull.rigid_body_mass
    mats[MAT_MA] = hull.added_mass
    mats[MAT_DLIN] = hull.linear_damping
    mats[MAT_DQUAD] = hull.quadratic_damping
    mats[MAT_G] = surface_restoring_matrix(hull, env.water_density, env.gravity)
    mats[MAT_MASK] = hull.added_mass_coriolis_mask
    w, b = hull.weight_and_buoyancy(env.gravity, env.water_density)
    cf, ld, pvs = hull.cross_flow, hull.lift_drag, hull.pvs
    hv = HULL_LAYOUT.build_row({
        "weight": w, "buoyancy": b, "center_of_gravity": hull.center_of_gravity,
        "center_of_buoyancy": hull.center_of_buoyancy,
        "surface": 1.0 if hull.surface is not None else 0.0,
        "cross_flow": 0.0 if cf is None else 1.0,
        "cross_flow_length": 0.0 if cf is None else cf.length,
        "cross_flow_draft": 0.0 if cf is None else cf.draft,
        "cross_flow_cd": 0.0 if cf is None else cf.drag_coefficient,
        "cross_flow_strips": 0.0 if cf is None else cf.strips,
        "lift_drag": 0.0 if ld is None else 1.0,
        "lift_drag_span": 0.0 if ld is None else ld.span,
        "lift_drag_area": 0.0 if ld is None else ld.area,
        "lift_drag_cd0": 0.0 if ld is None else ld.cd0,
        "lift_drag_cla": 0.0 if ld is None else ld.lift_slope,
        "lift_drag_oswald": 0.0 if ld is None else ld.oswald,
        "damping_schedule": hull.damping_speed_schedule,
        "masked_coriolis": 0.0 if np.all(hull.added_mass_coriolis_mask == 1.0) else 1.0,
        "height": hull.height if hull.height is not None else 0.0,
        "cross_flow_end_strips": 1.0 if pvs.cross_flow_end_strips else 0.0,
        "crb_relative": 1.0 if pvs.rigid_body_coriolis_relative else 0.0,
        "drag_density": 0.0 if pvs.drag_density is None else pvs.drag_density,  # 0: env's
        "restoring_linear": 1.0 if pvs.restoring_angles_linear else 0.0,
        "payload_mass": pvs.payload_mass, "payload_position": pvs.payload_position,
        "displaced_mass": (w if hull.surface is not None else b) / env.gravity,
        "froude_krylov_vertical": 0.0 if hull.surface is not None else 1.0})
    return mats, hv


def pack_environment(env: Environment, current_ned: np.ndarray | None = None) -> np.ndarray:
    """The environment vector (EV_SIZE,): water density, gravity, current (NED) and the NED
    disturbance wrench; the wave and wind entries zero (:mod:`marine_sim.core.sea` fills
    them during a run)."""
    return ENVIRONMENT_LAYOUT.build_row({
        "water_density": env.water_density, "gravity": env.gravity,
        "current": env.current if current_ned is None else current_ned,
        "disturbance": env.disturbance, "sea": 0.0, "fluid_acceleration": (0.0, 0.0, 0.0),
        "wave_wrench": (0.0,) * 6, "wind_wrench": (0.0,) * 6})
