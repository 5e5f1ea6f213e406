"""What PX4's HIL_ACTUATOR_CONTROLS may drive: the channel map's outputs, checked against what
PX4 shows, so that an output PX4 does not drive never becomes thrust.

PX4 fills the outputs its airframe does not drive.  Seen on PX4 v1.11 (HippoCampus fork,
airframe 1021_uuv_hippocampus, ``simulator_mavlink`` scaling; reference traces): while armed
**index 4 = -1.0** ((0 us - 1000) / 1000, the "throttle" slot) and **indices 5..15 = -3.0**
((0 us - 1500) / 500); disarmed, all 16 are 0.0.  For 56 ms after arming the four driven
outputs read -1.2 (outside -1..1).  A map written for another airframe (the BlueROV2 map,
t5..t8 on indices 4..7, direction -1) turned those fills into full thrust: the vehicle dove.

Rules (:class:`OutputGuard`, one per connection):

* **range**: a mapped value outside the map's ``range`` for that output (default [-1, 1]) is
  no output: neutral, counted in ``out_of_range``.  -3 and -1.2 never drive.
* **fill**: an exact -1.0 on an output that has not yet *moved* since the connection came up
  (been armed with a value inside its range other than -1.0) is taken for PX4's fill: neutral,
  counted in ``fill_values``.  A real output at armed neutral sits near 0, so it moves on its
  first armed frame.
* **mismatch**: a mapped output still not moved ``grace_frames`` armed frames after arming
  (1 s at 250 Hz), or a HEARTBEAT whose MAV_TYPE is not the map's ``mav_type`` (type 0,
  generic, which v1.11 sends on this link, says nothing), means the map is not for this
  airframe: from then on the link **refuses**: every thruster and fin stays neutral until
  PX4 reconnects (``refused_frames`` counts the frames); the reason is in ``mismatch`` and is
  logged as an error naming the map's airframe and PX4 version.
* outputs PX4 moves that the map does not use are logged once as a warning
  (``unmapped_moving``): the map may miss a thruster.
"""
from __future__ import annotations

import logging
import math

import numpy as np

FILL_THROTTLE = -1.0       # PX4 <= 1.13 fill of index 4 (and -3 elsewhere) while armed
MAV_TYPE_GENERIC = 0
MAV_AUTOPILOT_PX4 = 12
RANGE_TOLERANCE = 1e-6     # PX4 sends float32: its exact 1.0 may read 1.0000001

log = logging.getLogger("marine_sim.autopilot.px4")


class OutputGuard:
    """Channel-map outputs of one PX4 connection (module docstring)."""

    def __init__(self, cmap, status, grace_frames: int = 250):
        self.map, self.status, self.grace = cmap, status, int(grace_frames)
        self.channels = np.concatenate([cmap.thruster_channel,
                                        cmap.fin_channel[cmap.fin_channel >= 0]])
        n_t = len(cmap.thruster_channel)
        fins_used = cmap.fin_channel >= 0
        t_rng = cmap.thruster_range if cmap.thruster_range is not None else \
            np.tile([-1.0, 1.0], (n_t, 1))
        f_rng = cmap.fin_range if cmap.fin_range is not None else \
            np.tile([-1.0, 1.0], (len(cmap.fin_channel), 1))
        rng = np.vstack([t_rng, f_rng[fins_used]]) if len(self.channels) else np.zeros((0, 2))
        # per-frame work on Python scalars: a handful of outputs, numpy's call overhead
        # would dominate
        self._rules = [(int(c), float(lo) - RANGE_TOLERANCE, float(hi) + RANGE_TOLERANCE)
                       for c, (lo, hi) in zip(self.channels, rng)]
        self.unmapped = np.setdiff1d(np.arange(16), self.channels)
        self._zeros = [0.0] * len(self.channels)
        self.reset()

    def reset(self) -> None:
        """A new connection: nothing has moved, no mismatch."""
        self.moved = [False] * len(self.channels)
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
        st, moved = self.status, self.moved
        self.armed_frames += 1
        out = []
        for i, (c, low, high) in enumerate(self._rules):
            v = controls[c]
            if not math.isfinite(v):
                st.bad_outputs += 1
                v = 0.0
            elif v < low or v > high:
                st.out_of_range += 1
                v = 0.0
            elif not moved[i]:
                if v == FILL_THROTTLE:
                    st.fill_values += 1
                    v = 0.0
                else:
                    moved[i] = True
            out.append(v)
        if self.armed_frames % self.grace == 0:
            if not self.refusing and not all(moved):
                idle = [int(c) for c, m in zip(self.channels, moved) if not m]
                self.refuse(f"outputs {idle} never moved in {self.armed_frames} armed frames "
                            f"(PX4 fills outputs its airframe does not drive: -1 at index 4, "
                            f"-3 above)")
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
                               & (rest != FILL_THROTTLE)]
        if len(moving):
            self._warned_unmapped = True
            self.status.unmapped_moving = moving.tolist()
            log.warning("PX4 drives outputs %s that channel map %s does not use (is a "
                        "thruster missing from the map?)", moving.tolist(), self.map.source)
