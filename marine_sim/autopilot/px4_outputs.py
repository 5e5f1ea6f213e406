"""What PX4's HIL_ACTUATOR_CONTROLS may drive: the channel map's outputs, checked against what
PX4 shows, so that an output PX4 does not drive never becomes thrust.

PX4 fills the outputs its airframe does not drive.  Seen on PX4 v1.11 (HippoCampus fork,
airframe 1021_uuv_hippocampus, ``simulator_mavlink`` scaling; reference traces): while armed
**index 4 = -1.0** ((0 us - 1000) / 1000, the "throttle" slot) and **indices 5..15 = -3.0**
((0 us - 1500) / 500); disarmed, all 16 are 0.0.  For 56 ms after arming the four driven
outputs read -1.2 (outside -1..1).  A map written for another airframe (the BlueROV2 map,
t5..t8 on indices 4..7, direction -1) turned those fills into full thrust: the vehicle dove.

Where the fills come from (PX4 v1.11 ``simulator_mavlink.cpp`` ``send_controls``, the branch for
vehicles that are not multicopters): each output's pulse is scaled to -1..1 as
(pwm - 1500) / 500, except index 4, the throttle slot, scaled to 0..1 as (pwm - 1000) / 1000.
An output the airframe does not drive is 0 us: -3.0 everywhere, -1.0 at index 4. A driven
output is never 0 us (900 us right after arming, then 1000..2000 us), so an exact -1.0 at
any other index is a driven output at its lowest pulse (full reverse), never a fill.

Rules (:class:`OutputGuard`, one per connection), from what the map declares (its outputs,
their ranges, its PX4 version, airframe and MAV_TYPE):

* **range**: a mapped value outside the map's ``range`` for that output (default [-1, 1]) is
  no output: neutral, counted in ``out_of_range`` (the -1.2 of the first armed frames).
* **not driven**: a mapped output reading the 0 us value of its index (-3.0; -1.0 at index 4
  under a map for the mixer era, PX4 <= 1.13) while armed is an output the map says the
  airframe drives and PX4 does not: the map is not for this airframe. That frame and every
  later one is neutral: the link **refuses** (``fill_values`` counts the values,
  ``refused_frames`` the frames) until PX4 reconnects; the reason is in ``mismatch`` and is
  logged as an error naming the map's airframe and PX4 version. A HEARTBEAT whose MAV_TYPE is
  not the map's ``mav_type`` (type 0, generic, which v1.11 sends on this link, says nothing)
  refuses likewise. Every other in-range value, -1.0 included, is what PX4 drives.
* outputs PX4 moves that the map does not use are logged once as a warning
  (``unmapped_moving``): the map may miss a thruster.
"""
from __future__ import annotations

import logging
import math

import numpy as np

THROTTLE_SLOT = 4          # simulator_mavlink <= 1.13 scales this index 0..1, the rest -1..1
NOT_DRIVEN = -3.0          # (0 us - 1500) / 500: an output the airframe does not drive
NOT_DRIVEN_THROTTLE = -1.0  # (0 us - 1000) / 1000 at the throttle slot
UNMAPPED_CHECK_FRAMES = 250  # armed frames between two looks at the outputs the map leaves out
MAV_TYPE_GENERIC = 0
MAV_AUTOPILOT_PX4 = 12
RANGE_TOLERANCE = 1e-6     # PX4 sends float32: its exact 1.0 may read 1.0000001

log = logging.getLogger("marine_sim.autopilot.px4")


def mixer_era(version: str) -> bool:
    """True when a map's ``px4_version`` names PX4 <= 1.13 (mixers, ``simulator_mavlink``'s
    throttle slot), the version the traces show; False for ">=1.14" and later. Unreadable
    text counts as the mixer era: its 0 us fill at index 4 is then no output."""
    text = version.strip()
    digits = "".join(c if c.isdigit() or c == "." else " " for c in text).split()
    try:
        major, minor = (int(x) for x in (digits[0].split(".") + ["0"])[:2])
    except (IndexError, ValueError):
        return True
    return (major, minor) < (1, 14)


class OutputGuard:
    """Channel-map outputs of one PX4 connection (module docstring)."""

    def __init__(self, cmap, status, check_frames: int = UNMAPPED_CHECK_FRAMES):
        self.map, self.status, self.check_frames = cmap, status, int(check_frames)
        self.channels = np.concatenate([cmap.thruster_channel,
                                        cmap.fin_channel[cmap.fin_channel >= 0]])
        n_t = len(cmap.thruster_channel)
        fins_used = cmap.fin_channel >= 0
        t_rng = cmap.thruster_range if cmap.thruster_range is not None else \
            np.tile([-1.0, 1.0], (n_t, 1))
        f_rng = cmap.fin_range if cmap.fin_range is not None else \
            np.tile([-1.0, 1.0], (len(cmap.fin_channel), 1))
        rng = np.vstack([t_rng, f_rng[fins_used]]) if len(self.channels) else np.zeros((0, 2))
        throttle_fill = NOT_DRIVEN_THROTTLE if mixer_era(cmap.version or "") else NOT_DRIVEN
        # per-frame work on Python scalars: a handful of outputs, numpy's call overhead
        # would dominate. Per output: index, range, and the value of 0 us (not driven) there
        self._rules = [(int(c), float(lo) - RANGE_TOLERANCE, float(hi) + RANGE_TOLERANCE,
                        throttle_fill if int(c) == THROTTLE_SLOT else NOT_DRIVEN)
                       for c, (lo, hi) in zip(self.channels, rng)]
        self.unmapped = np.setdiff1d(np.arange(16), self.channels)
        self._fills = np.array([NOT_DRIVEN_THROTTLE if i == THROTTLE_SLOT else NOT_DRIVEN
                                for i in range(16)])
        self._zeros = [0.0] * len(self.channels)
        self.reset()

    def reset(self) -> None:
        """A new connection: no mismatch."""
        self.armed_frames = 0
        self.refusing = False
        self.status.mismatch = ""
        self._warned_unmapped = False

    def outputs(self, controls, armed: bool) -> list:
        """The mapped outputs (thrusters, then the driven fins; un-signed; a new list of
        floats) this frame may use: 0 where the rules say no output."""
        if not armed:
            self.armed_frames = 0
            return list(self._zeros)
        st = self.status
        self.armed_frames += 1
        out, idle = [], []
        for c, low, high, fill in self._rules:
            v = controls[c]
            if not math.isfinite(v):
                st.bad_outputs += 1
                v = 0.0
            elif v == fill:
                st.fill_values += 1
                idle.append(c)
                v = 0.0
            elif v < low or v > high:
                st.out_of_range += 1
                v = 0.0
            out.append(v)
        if idle and not self.refusing:
            self.refuse(f"mapped outputs {idle} read PX4's value for an output its airframe "
                        f"does not drive (0 us: -3, and -1 at index {THROTTLE_SLOT})")
        if self.armed_frames % self.check_frames == 0:
            self._check_unmapped(controls)
        if self.refusing:
            st.refused_frames += 1
            return list(self._zeros)
        return out

    def heartbeat(self, mav_type: int, autopilot: int) -> None:
        """Compare PX4's HEARTBEAT on the simulator link with the map."""
        want = self.map.mav_type
        if want is not None and mav_type not in (MAV_TYPE_GENERIC, want):
            self.refuse(f"PX4 reports MAV_TYPE {mav_type}, the map is for MAV_TYPE {want}")
        if autopilot != MAV_AUTOPILOT_PX4 and not self.status.mismatch:
            log.warning("HEARTBEAT autopilot %d on the PX4 link (PX4 is %d)", autopilot,
                        MAV_AUTOPILOT_PX4)

    def refuse(self, why: str) -> None:
        if self.refusing:
            return
        self.refusing = True
        m = self.map
        self.status.mismatch = (f"channel map {m.source} (airframe {m.airframe or '?'}, PX4 "
                                f"{m.version or '?'}) does not fit this PX4: {why}; all "
                                "thrusters held neutral (pass the map for this airframe with "
                                "--map / autopilot_map, then restart PX4)")
        log.error("REFUSING PX4 outputs: %s", self.status.mismatch)

    def _check_unmapped(self, controls) -> None:
        if self._warned_unmapped:
            return
        rest = np.asarray(controls, dtype=float)[self.unmapped]
        moving = self.unmapped[np.isfinite(rest) & (np.abs(rest) <= 1.0) & (rest != 0.0)
                               & (rest != self._fills[self.unmapped])]
        if len(moving):
            self._warned_unmapped = True
            self.status.unmapped_moving = moving.tolist()
            log.warning("PX4 drives outputs %s that channel map %s does not use (is a "
                        "thruster missing from the map?)", moving.tolist(), self.map.source)
