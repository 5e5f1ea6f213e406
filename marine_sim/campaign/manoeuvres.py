"""Manoeuvre metrics from a sampled trajectory (pure functions of arrays; SI, NED, rad).

Conventions: north, east [m] of the body origin; heading psi [rad] from north towards east
(unwrapped here); r [rad/s] positive turning to starboard. The "execute" time t_exec [s] is when
the manoeuvre's command was given; the track is measured from the position and heading there:
along = (p - p0) . (cos psi0, sin psi0), across = (p - p0) . (-sin psi0, cos psi0) (starboard +).
A metric the trajectory never reaches (a heading change not attained, a vehicle that never
stops) is nan, never a made-up number.
"""
from __future__ import annotations

import math

import numpy as np


def track_frame(t, north, east, psi, t_exec):
    """(index of t_exec, along [m], across [m], heading change [rad]) from the execute point."""
    i0 = int(np.searchsorted(t, t_exec - 1e-9))
    psi_u = np.unwrap(psi)
    psi0 = psi_u[i0]
    dn, de = north - north[i0], east - east[i0]
    along = dn * math.cos(psi0) + de * math.sin(psi0)
    across = -dn * math.sin(psi0) + de * math.cos(psi0)
    return i0, along, across, psi_u - psi0


def crossing(t, values, level, start=0):
    """The first time [s] at or after index ``start`` where ``values`` reaches ``level``
    (linear interpolation between samples), and that fraction's index; (nan, -1) if never."""
    v = np.asarray(values[start:], dtype=float) - level
    hits = np.flatnonzero((v[:-1] < 0) & (v[1:] >= 0))
    if v.size and v[0] >= 0:
        return float(t[start]), start
    if hits.size == 0:
        return math.nan, -1
    k = int(hits[0])
    frac = -v[k] / (v[k + 1] - v[k])
    return float(t[start + k] + frac * (t[start + k + 1] - t[start + k])), start + k


def _interp_at(t, values, when):
    return float(np.interp(when, t, values)) if math.isfinite(when) else math.nan


def turning_circle(t, north, east, psi, r, t_exec, steady_window):
    """advance [m] (along-track at 90 deg of heading change), transfer [m] (|across| at 90 deg),
    tactical_diameter [m] (|across| at 180 deg), steady_turn_rate [rad/s] (mean r over the last
    ``steady_window`` s) and steady_diameter [m] (2 U / |r| over that window, U the speed over
    ground)."""
    i0, along, across, dpsi = track_frame(t, north, east, psi, t_exec)
    turn = np.abs(dpsi)
    t90, _ = crossing(t, turn, 0.5 * math.pi, i0)
    t180, _ = crossing(t, turn, math.pi, i0)
    window = t >= t[-1] - steady_window
    rate = float(np.mean(r[window]))
    dt = np.diff(t)
    speed = np.hypot(np.diff(north), np.diff(east)) / dt
    mid = 0.5 * (t[1:] + t[:-1]) >= t[-1] - steady_window
    u_ground = float(np.mean(speed[mid])) if np.any(mid) else math.nan
    return {"advance": _interp_at(t, along, t90),
            "transfer": abs(_interp_at(t, across, t90)),
            "tactical_diameter": abs(_interp_at(t, across, t180)),
            "steady_turn_rate": rate,
            "steady_diameter": 2.0 * u_ground / abs(rate) if rate != 0 else math.inf}


def zigzag(t, psi, t_exec, switch_times, heading_change):
    """Overshoot angles [deg] of a zig-zag: overshoot k is the largest |heading change|
    between the k-th rudder reversal (switch_times[k-1]) and the next one, less the
    ``heading_change`` [rad] that triggered it. As ITTC Recommended Procedure 7.5-04-02-01
    (Full Scale Manoeuvring Trials, 2017, 2.2.2) defines them: initial_turning_time [s] from
    the first execute (``t_exec``) to the second execute (the first reversal);
    time_to_check [s] ("time to check yaw") from the second execute to the first heading peak,
    where the yaw is checked (so execute to peak is their sum)."""
    i0 = int(np.searchsorted(t, t_exec - 1e-9))
    dpsi = np.abs(np.unwrap(psi) - np.unwrap(psi)[i0])
    out = {"initial_turning_time": (switch_times[0] - t_exec) if switch_times else math.nan}
    bounds = list(switch_times) + [math.inf]
    peak_time = math.nan
    for k in (1, 2):
        if len(switch_times) < k:
            out[f"overshoot_{k}_deg"] = math.nan
            continue
        sel = (t >= bounds[k - 1]) & (t < bounds[k])
        complete = math.isfinite(bounds[k]) or np.argmax(dpsi[sel]) < sel.sum() - 1
        out[f"overshoot_{k}_deg"] = (math.degrees(float(np.max(dpsi[sel])) - heading_change)
                                     if np.any(sel) and complete else math.nan)
        if k == 1 and np.any(sel) and complete:
            peak_time = float(t[sel][np.argmax(dpsi[sel])])
    out["time_to_check"] = peak_time - switch_times[0] if switch_times else math.nan
    return out


def imo_zigzag_limits(length, speed, rudder_deg, heading_deg):
    """IMO MSC.137(76) Annex 5.3.3 (yaw-checking and course-keeping) limits [deg] on the
    first and second overshoot of the 10/10 zig-zag (rudder 10 deg, reversed at 10 deg of
    heading change) and the first of the 20/20, from L/V [s] (length [m] between
    perpendiculars, approach speed [m/s]); (nan, nan) for any other test."""
    lv = length / speed
    if rudder_deg == 10 and heading_deg == 10:
        first = 10.0 if lv < 10 else (20.0 if lv >= 30 else 5.0 + 0.5 * lv)
        second = 25.0 if lv < 10 else (40.0 if lv >= 30 else 17.5 + 0.75 * lv)
        return first, second
    if rudder_deg == 20 and heading_deg == 20:
        return 25.0, math.nan
    return math.nan, math.nan


def stopping(t, north, east, psi, t_exec, stop_speed):
    """track_reach [m] (along-track from the stop order to where the speed over ground first
    falls to ``stop_speed`` [m/s]), lateral_deviation [m] (|across| there), stopping_time [s]."""
    i0, along, across, _ = track_frame(t, north, east, psi, t_exec)
    speed = np.empty_like(t)
    speed[1:-1] = np.hypot(north[2:] - north[:-2], east[2:] - east[:-2]) / (t[2:] - t[:-2])
    speed[0] = speed[1] if t.size > 2 else 0.0
    speed[-1] = np.hypot(north[-1] - north[-2], east[-1] - east[-2]) / (t[-1] - t[-2])
    when, _ = crossing(t, -speed, -stop_speed, i0)
    return {"track_reach": _interp_at(t, along, when),
            "lateral_deviation": abs(_interp_at(t, across, when)),
            "stopping_time": when - t_exec}


def pull_out(t, r, t_release, window):
    """turn_rate_at_release [rad/s] (mean r over ``window`` s before the rudder returns to
    zero), residual_turn_rate [rad/s] (mean r over the last ``window`` s of the run) and their
    ratio (near 0: directionally stable; near 1: the turn persists)."""
    before = (t > t_release - window) & (t <= t_release)
    after = t >= t[-1] - window
    r0, r1 = float(np.mean(r[before])), float(np.mean(r[after]))
    return {"turn_rate_at_release": r0, "residual_turn_rate": r1,
            "residual_ratio": r1 / r0 if r0 != 0 else math.nan}


def step_response(t, y, t_step, y0, y1, band):
    """Of a step of the setpoint from y0 to y1 at t_step: overshoot [units of y] beyond y1 (0
    when none), rise_time [s] from 10 % to 90 % of the step, settling_time [s] after the step
    until |y - y1| stays within ``band`` * |y1 - y0|, steady_error [units] at the end."""
    i0 = int(np.searchsorted(t, t_step - 1e-9))
    step = y1 - y0
    sign = 1.0 if step >= 0 else -1.0
    frac = sign * (y - y0) / abs(step)
    t10, _ = crossing(t, frac, 0.1, i0)
    t90, _ = crossing(t, frac, 0.9, i0)
    outside = np.flatnonzero(np.abs(y[i0:] - y1) > band * abs(step))
    if outside.size == 0:
        settle = 0.0
    elif outside[-1] + i0 == t.size - 1:
        settle = math.nan
    else:
        settle = float(t[i0 + outside[-1] + 1] - t_step)
    return {"overshoot": max(0.0, float(np.max(sign * (y[i0:] - y1)))),
            "rise_time": t90 - t10, "settling_time": settle,
            "steady_error": float(y[-1] - y1)}


def station_error(t, north, east, target, settle_time, radius):
    """max_error, rms_error [m] (horizontal distance to ``target`` after ``settle_time`` [s]),
    final_error [m], time_outside [s] (time after settle_time farther than ``radius`` [m])."""
    err = np.hypot(north - target[0], east - target[1])
    sel = t >= settle_time
    dt = np.diff(t, prepend=t[0])
    return {"max_error": float(np.max(err[sel])),
            "rms_error": float(np.sqrt(np.mean(err[sel] ** 2))),
            "final_error": float(err[-1]),
            "time_outside": float(np.sum(dt[sel] * (err[sel] > radius)))}
