"""The scenarios whose commands depend on time only (turning circle, stopping, pull-out,
command script): their command as a function of t and their metrics from the trajectory.

Kept apart from the loop that runs them, so that one sample (:func:`scenarios.run_scenario`)
and a batch of samples in one kernel (:mod:`marine_sim.campaign.batched`) apply the same
commands and compute the same metrics.
"""
from __future__ import annotations

import math

import numpy as np

from marine_sim.campaign import manoeuvres

OPEN_LOOP = ("turning_circle", "stopping", "pull_out", "command_script")


def _rudder(sc):
    return np.asarray(sc["approach"]) + math.radians(sc["rudder_deg"]) * np.asarray(sc["steer"])


def command(sc: dict):
    """The input vector (wrench, thruster commands, fin commands) held from t [s] on."""
    kind, t0 = sc["type"], sc["approach_time"]
    approach = np.asarray(sc["approach"], dtype=float)
    if kind == "turning_circle":
        turn = _rudder(sc)
        return lambda t: turn if t >= t0 - 1e-9 else approach
    if kind == "stopping":
        stop = np.asarray(sc["stop"], dtype=float)
        return lambda t: stop if t >= t0 - 1e-9 else approach
    if kind == "pull_out":
        turn, t1 = _rudder(sc), t0 + sc["turn_time"]
        return lambda t: turn if t0 - 1e-9 <= t < t1 - 1e-9 else approach
    steps = sc["steps"]
    times = [s[0] for s in steps]
    values = [np.asarray(s[1], dtype=float) for s in steps]
    zero = np.zeros_like(values[0])

    def script(t):
        k = int(np.searchsorted(times, t + 1e-9, side="right")) - 1
        return values[k] if k >= 0 else zero
    return script


def _imo(sc: dict, checks) -> float:
    """1.0 when every (value, limit in ship lengths) meets IMO MSC.137(76) 5.3 (a value never
    reached fails), 0.0 otherwise, nan without a ``length``."""
    if sc.get("length") is None:
        return math.nan
    return float(all(math.isfinite(v) and v <= k * sc["length"] for v, k in checks))


def metrics(sc: dict, traj) -> dict:
    """The scenario's metrics of a Trajectory (t, eta, nu)."""
    kind, t0 = sc["type"], sc["approach_time"]
    t, e, nu = traj.t, traj.eta, traj.nu
    if kind == "turning_circle":
        out = manoeuvres.turning_circle(t, e[:, 0], e[:, 1], e[:, 5], nu[:, 5], t0,
                                        sc["steady_window"])
        return dict(out, imo_pass=_imo(sc, [(out["advance"], 4.5), (out["tactical_diameter"],
                                                                     5.0)]))
    if kind == "stopping":
        out = manoeuvres.stopping(t, e[:, 0], e[:, 1], e[:, 5], t0, sc["stop_speed"])
        return dict(out, imo_pass=_imo(sc, [(out["track_reach"], 15.0)]))
    if kind == "pull_out":
        return manoeuvres.pull_out(t, nu[:, 5], t0 + sc["turn_time"], sc["window"])
    return {}
