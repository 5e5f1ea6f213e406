"""The time-varying environment at one vehicle: waves, wind and the varying current, evaluated
at its position and written into the kernels' environment vector.

:class:`SeaField` is what :class:`~marine_sim.core.simulator.Simulator` holds when its
:class:`~marine_sim.core.environment.Environment` varies in time. Each update (at least every
``wave_update_period``; the simulator splits a longer step) evaluates, at the vehicle's pose
and the time then:

* the current: the (Gauss-Markov or speed/direction varying) base current times the depth
  profile's factor, plus the waves' orbital velocity (NED), so damping, cross-flow, lift and
  the propellers' advance speed all see the flow relative to the moving water;
* the water's material acceleration Du/Dt = du/dt + (u . grad) u (NED), for the added-mass
  and Froude-Krylov terms of :func:`marine_sim.core.dynamics.sea_forces` (the local one alone
  would pull a body riding the orbits down: :mod:`marine_sim.core.waves`);
* a surface craft's first-order wave excitation (body FRD): the vehicle file's force RAO, or
  the Froude-Krylov force on its box (:func:`marine_sim.core.waves.box_excitation`);
  the kinematics, elevation and box force through their compiled fast path
  (:func:`marine_sim.core.waves.sea_at_fast`);
* the wind wrench on a craft whose file gives ``wind_loads``
  (:func:`marine_sim.core.wind.wind_wrench`).

The kinematics are taken at the body origin, a surface craft's at half its box draft below the
mean surface. They are held constant over an update (the waves' periods are seconds; the
update 10 ms by default), so the integration stays the fixed-step RK4 of the calm sea.
"""
from __future__ import annotations

import math

import numpy as np

from marine_sim.core.environment import Environment, current_variation_update
from marine_sim.core.kinematics import rotation_matrix
from marine_sim.core.model import (EV_CURRENT, EV_FLUID_ACC, EV_SEA, EV_WAVE_WRENCH,
                                   EV_WIND_WRENCH)
from marine_sim.core.waves import WaveBox, rao_excitation, realise, sea_at_fast
from marine_sim.core.wind import realise_gusts, wind_velocity_ned, wind_wrench


def default_wave_box(hull) -> WaveBox:
    """A surface craft's box when its file gives none: length and draft of its cross-flow
    section (else a square waterplane, draft half its side), beam A_wp / L, centred at the
    centre of flotation."""
    area = hull.surface.waterplane_area
    if hull.cross_flow is not None:
        length, draft = hull.cross_flow.length, hull.cross_flow.draft
    else:
        length = math.sqrt(area)
        draft = 0.5 * length
    return WaveBox(length=length, beam=area / length, draft=draft,
                   center_x=hull.surface.center_of_flotation_x)


class SeaField:
    """Waves, wind and the varying current of ``env`` at one vehicle of hull ``hull``; the
    current's random walk draws from ``rng`` (the simulator's stream)."""

    def __init__(self, env: Environment, hull, rng: np.random.Generator):
        self.env, self.hull, self.rng = env, hull, rng
        self.surface = hull.surface is not None
        depth = env.seabed.depth if env.seabed.present else math.inf
        self.waves = (realise(env.waves, depth, env.gravity) if env.waves is not None
                      else None)
        self.gusts = realise_gusts(env.wind) if env.wind is not None else None
        self.box = None
        if self.surface and self.waves is not None and hull.force_rao is None:
            self.box = hull.wave_box or default_wave_box(hull)
        self.kinematics_depth = 0.5 * self.box.draft if self.box is not None else 0.0
        self._rao_cache: dict = {}
        self._out = np.zeros(16)
        b = self.box
        self._box = (np.array([b.length, b.beam, b.draft, b.center_x]) if b is not None
                     else np.zeros(4))
        self._rho_g = env.water_density * env.gravity
        self.sea = env.waves is not None or (env.wind is not None
                                             and hull.wind_loads is not None)
        mean = env.current
        self.mean_speed = math.hypot(mean[0], mean[1])
        self.mean_direction = math.atan2(mean[1], mean[0])
        self.reset()

    def reset(self) -> None:
        self.speed, self.direction = self.mean_speed, self.mean_direction
        self.elevation = 0.0

    def advance_current(self, dt: float) -> None:
        """The speed/direction random walk over dt [s] (no-op without a variation)."""
        var = self.env.current_variation
        if var is not None:
            self.speed, self.direction = current_variation_update(
                self.speed, self.direction, self.mean_speed, self.mean_direction, var, dt,
                self.rng)

    def base_current(self, gauss_markov_current: np.ndarray) -> np.ndarray:
        """The current before the depth profile and the waves (NED) [m/s]."""
        if self.env.current_variation is None:
            return gauss_markov_current
        return np.array([self.speed * math.cos(self.direction),
                         self.speed * math.sin(self.direction), self.env.current[2]])

    def update(self, t: float, x: np.ndarray, ev: np.ndarray,
               gauss_markov_current: np.ndarray) -> None:
        """Write the current, acceleration, excitation and wind entries of ``ev`` for state x
        (the kernels' layout) at time t [s]."""
        p = x[0:3]
        current = self.base_current(gauss_markov_current) * self.env.profile_factor(
            max(float(p[2]), 0.0))
        acc = np.zeros(3)
        wave_wrench = np.zeros(6)
        wind = np.zeros(6)
        rot = None
        if self.waves is not None:
            c, out = self.waves, self._out
            heading = 0.0
            if self.surface:
                rot = np.asarray(rotation_matrix(x[3:7]))
                heading = math.atan2(rot[1, 0], rot[0, 0])
            sea_at_fast(c.amplitude, c.omega, c.k, c.direction, c.phase, c.depth, p[0], p[1],
                        p[2] + self.kinematics_depth, t, heading, self._box, self._rho_g, out)
            current = current + out[0:3]
            acc = out[3:6] + out[13:16]    # the material acceleration Du/Dt
            self.elevation = float(out[6])
            if self.box is not None:
                wave_wrench = out[7:13].copy()
            elif self.surface:
                wave_wrench = rao_excitation(c, self.hull.force_rao, p[0], p[1], heading, t,
                                             self._rao_cache)
        if self.env.wind is not None and self.hull.wind_loads is not None:
            if rot is None:
                rot = np.asarray(rotation_matrix(x[3:7]))
            speed = self.env.wind.speed + (self.gusts.speed(t) if self.gusts is not None
                                           else 0.0)
            wind = wind_wrench(self.hull.wind_loads, self.env.air_density,
                               wind_velocity_ned(speed, self.env.wind.direction), rot, x[7:13])
        ev[EV_CURRENT:EV_CURRENT + 3] = current
        ev[EV_SEA] = 1.0 if self.sea else 0.0
        ev[EV_FLUID_ACC:EV_FLUID_ACC + 3] = acc
        ev[EV_WAVE_WRENCH:EV_WAVE_WRENCH + 6] = wave_wrench
        ev[EV_WIND_WRENCH:EV_WIND_WRENCH + 6] = wind
