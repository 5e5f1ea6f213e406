"""The closed-loop scenarios (zig-zag, depth step, station keeping): their controllers,
vectorised across samples, and their metrics.

A controller sees the states of N samples, ``x`` (N, 13): position NED [m], quaternion
(w, x, y, z), nu (u, v, w [m/s], p, q, r [rad/s], FRD), and returns their inputs (N, 6 + m + k)
for the next control step of ``dt`` seconds (see :mod:`marine_sim.campaign.scenarios` for the
input layout). One sample (:func:`scenarios.run_scenario`, N = 1) and a chunk stepped together
in the batch kernel (:mod:`marine_sim.campaign.batched`) run this same code, so they apply the
same commands and compute the same metrics.
"""
from __future__ import annotations

import math

import numpy as np

from marine_sim.campaign import manoeuvres

CLOSED_LOOP = ("zigzag", "depth_step", "station_keeping")
TWO_PI = 2.0 * math.pi


def yaw_of(x: np.ndarray) -> np.ndarray:
    """ZYX yaw [rad] in (-pi, pi] of each row's quaternion (columns 3:7)."""
    w, qx, qy, qz = x[:, 3], x[:, 4], x[:, 5], x[:, 6]
    return np.arctan2(2.0 * (w * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


def wrap(a: np.ndarray) -> np.ndarray:
    """The IEEE remainder of ``a`` by 2 pi (``math.remainder``), in [-pi, pi]: fmod is exact
    and so is the one subtraction of 2 pi after it (Sterbenz)."""
    r = np.fmod(a, TWO_PI)
    return np.where(r > math.pi, r - TWO_PI, np.where(r < -math.pi, r + TWO_PI, r))


class ZigZag:
    """Rudder +-``rudder_deg`` from ``approach_time`` on, reversed each time the unwrapped
    heading has moved ``heading_deg`` from the heading at the execute time (MSC.137(76) Annex
    5.3.3); ``switches[k]``: sample k's reversal times [s]."""

    def __init__(self, sc: dict, dt: float, x0: np.ndarray):
        n = len(x0)
        self.t0, self.limit = sc["approach_time"], math.radians(sc["heading_deg"])
        self.approach = np.asarray(sc["approach"], dtype=float)
        self.rudder = math.radians(sc["rudder_deg"]) * np.asarray(sc["steer"], dtype=float)
        self.sign = np.ones(n)
        self.heading = yaw_of(x0)
        self._prev = self.heading.copy()
        self.psi0 = None
        self.switches = [[] for _ in range(n)]

    def command(self, t: float, x: np.ndarray) -> np.ndarray:
        yaw = yaw_of(x)
        self.heading = self.heading + wrap(yaw - self._prev)    # unwrapped, a step at a time
        self._prev = yaw
        if t < self.t0 - 1e-9:
            return np.broadcast_to(self.approach, (len(x), self.approach.size))
        if self.psi0 is None:
            self.psi0 = self.heading.copy()
        flip = self.sign * (self.heading - self.psi0) >= self.limit
        for k in np.flatnonzero(flip):
            self.switches[k].append(float(t))
        self.sign = np.where(flip, -self.sign, self.sign)
        return self.approach + self.sign[:, None] * self.rudder

    def metrics(self, sc: dict, k: int, traj) -> dict:
        return zigzag_metrics(sc, traj, self.switches[k])


class DepthStep:
    """The stated PID Z = kp e + ki int(e) + kd de/dt, e = z_ref - z [m], through the
    ``heave`` input per N; z_ref steps from the start depth by ``step`` at ``step_time``."""

    def __init__(self, sc: dict, dt: float, x0: np.ndarray):
        self.sc, self.dt = sc, dt
        self.z0 = x0[:, 2].copy()
        self.z1 = self.z0 + sc["step"]
        self.integral = np.zeros(len(x0))
        self.prev = None
        self.base = np.asarray(sc["approach"], dtype=float)
        self.heave = np.asarray(sc["heave"], dtype=float)

    def command(self, t: float, x: np.ndarray) -> np.ndarray:
        sc = self.sc
        ref = self.z1 if t >= sc["step_time"] - 1e-9 else self.z0
        err = ref - x[:, 2]
        self.integral = self.integral + err * self.dt
        deriv = np.zeros_like(err) if self.prev is None else (err - self.prev) / self.dt
        self.prev = err
        gain = sc["kp"] * err + sc["ki"] * self.integral + sc["kd"] * deriv
        return self.base + gain[:, None] * self.heave

    def metrics(self, sc: dict, k: int, traj) -> dict:
        return manoeuvres.step_response(traj.t, traj.eta[:, 2], sc["step_time"],
                                        float(self.z0[k]), float(self.z1[k]), sc["band"])


class StationKeeping:
    """The stated PID on the NED position error rotated into the body frame (``surge``,
    ``sway`` inputs per N), PD on heading (``yaw`` per N m) and depth (``heave`` per N),
    holding the start position, heading and depth."""

    def __init__(self, sc: dict, dt: float, x0: np.ndarray):
        self.sc, self.dt = sc, dt
        self.target = x0[:, 0:2].copy()
        self.psi_ref, self.z_ref = yaw_of(x0), x0[:, 2].copy()
        self.integral = np.zeros((len(x0), 2))
        self.base = np.asarray(sc["approach"], dtype=float)
        self.inputs = [np.asarray(sc[k], dtype=float) for k in ("surge", "sway", "yaw", "heave")]

    def command(self, t: float, x: np.ndarray) -> np.ndarray:
        sc = self.sc
        psi, nu = yaw_of(x), x[:, 7:13]
        err = self.target - x[:, 0:2]
        c, s = np.cos(psi), np.sin(psi)
        self.integral = self.integral + err * self.dt
        i_n, i_e = self.integral[:, 0], self.integral[:, 1]
        surge = (sc["kp"] * (c * err[:, 0] + s * err[:, 1]) + sc["ki"] * (c * i_n + s * i_e)
                 - sc["kd"] * nu[:, 0])
        sway = (sc["kp"] * (-s * err[:, 0] + c * err[:, 1]) + sc["ki"] * (-s * i_n + c * i_e)
                - sc["kd"] * nu[:, 1])
        moment = sc["kp_yaw"] * wrap(self.psi_ref - psi) - sc["kd_yaw"] * nu[:, 5]
        lift = sc["kp_depth"] * (self.z_ref - x[:, 2]) - sc["kd_depth"] * nu[:, 2]
        fs, fw, fy, fh = self.inputs
        return (self.base + surge[:, None] * fs + sway[:, None] * fw + moment[:, None] * fy
                + lift[:, None] * fh)

    def metrics(self, sc: dict, k: int, traj) -> dict:
        e = traj.eta
        return manoeuvres.station_error(traj.t, e[:, 0], e[:, 1], self.target[k],
                                        sc["settle_time"], sc["radius"])


CONTROLLERS = {"zigzag": ZigZag, "depth_step": DepthStep, "station_keeping": StationKeeping}


def controller(sc: dict, dt: float, x0: np.ndarray):
    """The scenario's controller for the samples whose start states are the rows of x0."""
    return CONTROLLERS[sc["type"]](sc, dt, np.asarray(x0, dtype=float)[:, :13])


def zigzag_metrics(sc: dict, traj, switches: list) -> dict:
    """Overshoots, initial turning time, time to check and initial turning distance of a
    zig-zag run (:func:`manoeuvres.zigzag`) and, with a ``length``, the MSC.137(76) Annex
    5.3.3 limits and imo_pass (10/10 also needs initial_turning_distance <= 2.5 L)."""
    t, eta, nu = traj.t, traj.eta, traj.nu
    t0, limit = sc["approach_time"], math.radians(sc["heading_deg"])
    out = manoeuvres.zigzag(t, eta[:, 5], t0, switches, limit)
    i0 = int(np.searchsorted(t, t0 - 1e-9))
    first, second = math.nan, math.nan
    if sc["length"] is not None:
        first, second = manoeuvres.imo_zigzag_limits(sc["length"],
                                                     float(np.hypot(*nu[i0, :2])),
                                                     sc["rudder_deg"], sc["heading_deg"])
    upto = t <= (switches[0] if switches else -1.0)
    steps = np.hypot(np.diff(eta[:, 0]), np.diff(eta[:, 1]))
    out["initial_turning_distance"] = (float(np.sum(steps[i0:][upto[i0 + 1:]]))
                                       if switches else math.nan)
    checks = [(out["overshoot_1_deg"], first), (out["overshoot_2_deg"], second)]
    if sc["length"] is not None and sc["rudder_deg"] == 10 and sc["heading_deg"] == 10:
        checks.append((out["initial_turning_distance"], 2.5 * sc["length"]))
    checked = [(o, lim) for o, lim in checks if math.isfinite(lim)]
    out.update(imo_overshoot_1_limit_deg=first, imo_overshoot_2_limit_deg=second,
               imo_pass=float(all(o <= lim for o, lim in checked)) if checked else math.nan)
    return out
