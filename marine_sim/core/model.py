"""Vehicle hull parameters as plain, immutable data, and their packing for the kernels.

``HullParams`` holds what a vehicle file says (SI, FRD body frame, positive magnitudes);
``pack_hull`` turns it plus an :class:`Environment` into the flat float64 arrays that the
compiled dynamics read (the layout is private to :mod:`marine_sim.core.dynamics`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from marine_sim.core.environment import Environment
from marine_sim.core.rigid_body import rigid_body_mass_matrix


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
    on one by one (``pvs_compatibility:``; reference/vehicles.md §4); all off by default, the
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


# indices into the packed hull vector
HV_WEIGHT, HV_BUOYANCY, HV_RG, HV_RB, HV_SURFACE = 0, 1, 2, 5, 8
HV_CF, HV_CF_LENGTH, HV_CF_DRAFT, HV_CF_CD, HV_CF_STRIPS = 9, 10, 11, 12, 13
HV_LD, HV_LD_SPAN, HV_LD_AREA, HV_LD_CD0, HV_LD_CLA, HV_LD_E = 14, 15, 16, 17, 18, 19
HV_SCHEDULE, HV_MASKED, HV_HEIGHT = 20, 26, 27
HV_CF_ENDS, HV_CRB_RELATIVE, HV_DRAG_RHO = 28, 29, 30                # PvsCompatibility
HV_RESTORE_LINEAR, HV_PAYLOAD_M, HV_PAYLOAD_R, HV_SIZE = 31, 32, 33, 36
# indices into the stacked matrices
MAT_MINV, MAT_MRB, MAT_MA, MAT_DLIN, MAT_DQUAD, MAT_G, MAT_MASK, MAT_COUNT = range(8)
# environment vector
EV_RHO, EV_G, EV_CURRENT, EV_DISTURBANCE, EV_SIZE = 0, 1, 2, 5, 11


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
    """(mats (7,6,6), hull_vector (HV_SIZE,)) for the compiled dynamics."""
    mats = np.zeros((MAT_COUNT, 6, 6))
    m = hull.mass_matrix
    mats[MAT_MINV] = np.linalg.inv(m)
    mats[MAT_MRB] = hull.rigid_body_mass
    mats[MAT_MA] = hull.added_mass
    mats[MAT_DLIN] = hull.linear_damping
    mats[MAT_DQUAD] = hull.quadratic_damping
    mats[MAT_G] = surface_restoring_matrix(hull, env.water_density, env.gravity)
    mats[MAT_MASK] = hull.added_mass_coriolis_mask
    hv = np.zeros(HV_SIZE)
    w, b = hull.weight_and_buoyancy(env.gravity, env.water_density)
    hv[HV_WEIGHT], hv[HV_BUOYANCY] = w, b
    hv[HV_RG:HV_RG + 3] = hull.center_of_gravity
    hv[HV_RB:HV_RB + 3] = hull.center_of_buoyancy
    hv[HV_SURFACE] = 1.0 if hull.surface is not None else 0.0
    if hull.cross_flow is not None:
        cf = hull.cross_flow
        hv[HV_CF], hv[HV_CF_LENGTH], hv[HV_CF_DRAFT] = 1.0, cf.length, cf.draft
        hv[HV_CF_CD], hv[HV_CF_STRIPS] = cf.drag_coefficient, cf.strips
    if hull.lift_drag is not None:
        ld = hull.lift_drag
        hv[HV_LD], hv[HV_LD_SPAN], hv[HV_LD_AREA] = 1.0, ld.span, ld.area
        hv[HV_LD_CD0], hv[HV_LD_CLA], hv[HV_LD_E] = ld.cd0, ld.lift_slope, ld.oswald
    hv[HV_SCHEDULE:HV_SCHEDULE + 6] = hull.damping_speed_schedule
    hv[HV_MASKED] = 0.0 if np.all(hull.added_mass_coriolis_mask == 1.0) else 1.0
    hv[HV_HEIGHT] = hull.height if hull.height is not None else 0.0
    pvs = hull.pvs
    hv[HV_CF_ENDS] = 1.0 if pvs.cross_flow_end_strips else 0.0
    hv[HV_CRB_RELATIVE] = 1.0 if pvs.rigid_body_coriolis_relative else 0.0
    hv[HV_DRAG_RHO] = 0.0 if pvs.drag_density is None else pvs.drag_density  # 0: environment
    hv[HV_RESTORE_LINEAR] = 1.0 if pvs.restoring_angles_linear else 0.0
    hv[HV_PAYLOAD_M] = pvs.payload_mass
    hv[HV_PAYLOAD_R:HV_PAYLOAD_R + 3] = pvs.payload_position
    return mats, hv


def pack_environment(env: Environment, current_ned: np.ndarray | None = None) -> np.ndarray:
    ev = np.zeros(EV_SIZE)
    ev[EV_RHO], ev[EV_G] = env.water_density, env.gravity
    ev[EV_CURRENT:EV_CURRENT + 3] = env.current if current_ned is None else current_ned
    ev[EV_DISTURBANCE:EV_DISTURBANCE + 6] = env.disturbance
    return ev
