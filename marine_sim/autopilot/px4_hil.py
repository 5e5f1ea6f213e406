"""PX4 ``simulator_mavlink`` HIL link: TCP server (PX4 connects), MAVLink 2, lockstep
(PX4 src/modules/simulator/simulator_mavlink.cpp, v1.11; docs/sources.md).

Per frame: HIL_SENSOR (always; accel/gyro from the plant's IMU with noise, magnetometer
[gauss], absolute pressure [hPa] per ``pressure``: "air_equivalent" (default) the air pressure
whose standard-atmosphere altitude is -depth (PX4 turns abs_pressure into altitude with the
ISA and ignores pressure_alt: seen on v1.11, where water pressure at 1 m reads as ~800 m; a
water medium for the baro is still an open request, PX4 issue #20073), "water" the physical
atmosphere + rho g depth; pressure altitude = -depth, water
temperature, fields_updated 0x1BFF = accel | gyro | mag | baro), HIL_GPS from the plant's GNSS
receiver (the vehicle file's antenna, origin, noise and rate; eph/epv = its horizontal /
vertical std in cm, as PX4 reads them) while the antenna is above water,
HIL_STATE_QUATERNION (ground truth) at the interval PX4 asks for with SET_MESSAGE_INTERVAL
(COMMAND_LONG 511, param1 115), and ODOMETRY (true pose in LOCAL_NED, velocity in BODY_FRD,
estimator VISION: PX4's UUV defaults fuse external vision, not GPS) at ``odometry_rate`` Hz
when it is set.  ``time_usec`` = sim time + one sensor period (PX4 treats timestamp 0 as
"never"), strictly increasing.

Lockstep: the plant steps exactly one sensor period per HIL_ACTUATOR_CONTROLS whose
``time_usec`` echoes the last HIL_SENSOR's.  While PX4 boots it answers nothing (about 50
frames): until its first answer the link waits ``boot_wait`` seconds per frame, then steps
one sensor period with the thrusters undriven and sends the next frame (time advances by the
sensor period while unanswered; ``status.unanswered`` counts those frames).  After the first
answer it blocks; PX4 silent for ``silence_timeout`` s -> state ``paused`` (physics stops).
A new TCP connection (PX4 restarted) resets the plant.  controls[] -> thrusters through the
channel map, checked by :class:`~marine_sim.autopilot.px4_outputs.OutputGuard`: outputs are
zero unless ``mode`` has the armed bit (128); values outside the map's range, PX4's fill
values (-1 at index 4, -3 above) and non-finite values are no output (counted), and a map that
does not fit the airframe PX4 shows is refused (all neutral, ``status.mismatch`` says why).

Geodesy: NED -> WGS-84 by :func:`marine_sim.sensors.geodesy.ned_to_geodetic` (exact
NED -> ECEF -> geodetic about the GNSS origin of the vehicle file, or ``origin``).
"""
from __future__ import annotations

import math
import socket
import time
from dataclasses import dataclass, field

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from marine_sim.autopilot.mavlink_frames import FrameDecoder, FramePacker
from marine_sim.autopilot.px4_outputs import OutputGuard
from marine_sim.sensors.geodesy import GeodeticOrigin, ned_to_geodetic

PRESSURE_CHOICES = ("air_equivalent", "water")
# ISA troposphere as PX4's VehicleAirData inverts it (p0 101325 Pa, T0 288.15 K, lapse
# 0.0065 K/m, g / (R L) = 9.80665 / (287.05 x 0.0065))
ISA_P0, ISA_T0, ISA_LAPSE, ISA_EXPONENT = 101325.0, 288.15, 0.0065, 5.25588
FIELDS_ALL = 0x1BFF            # acc 0x7 | gyro 0x38 | mag 0x1C0 | baro 0x1A00
MODE_ARMED = 128
MSG_HIL_STATE_QUATERNION = 115


def air_equivalent_pressure_pa(altitude_m: float) -> float:
    """The air pressure [Pa] whose standard-atmosphere altitude is ``altitude_m`` [m] (give it
    -depth): what PX4, which turns HIL_SENSOR ``abs_pressure`` into altitude with the ISA
    and ignores ``pressure_alt``, must read so that its baro height is the vehicle's height."""
    return ISA_P0 * (1.0 - ISA_LAPSE * altitude_m / ISA_T0) ** ISA_EXPONENT


@dataclass
class Px4LinkStatus:
    state: str = "listening"     # listening | booting | running | paused | stopped
    frames: int = 0              # physics steps
    answered: int = 0            # lockstep answers that stepped the physics
    unanswered: int = 0          # boot frames stepped without an answer
    bad_packets: int = 0
    stale_answers: int = 0       # HIL_ACTUATOR_CONTROLS for an older sensor frame
    bad_outputs: int = 0         # non-finite controls
    out_of_range: int = 0        # mapped controls outside the map's range (-> neutral)
    fill_values: int = 0         # mapped controls at PX4's 0 us value (not driven: refused)
    refused_frames: int = 0      # armed frames with every output held neutral (map mismatch)
    mismatch: str = ""           # why the map was refused ("" = it fits)
    unmapped_moving: list = field(default_factory=list)   # outputs PX4 drives, map does not
    restarts: int = 0            # reconnections
    gps_sent: int = 0
    odometry_sent: int = 0
    armed: bool = False


class Px4HilLink:
    """One PX4 in lockstep with ``plant`` (module docstring)."""

    def __init__(self, plant, control_map, port: int = 4560, host: str = "127.0.0.1", *,
                 sensor_period_us: int = 4000, origin: GeodeticOrigin | None = None,
                 boot_wait: float = 0.005, silence_timeout: float = 1.0,
                 odometry_rate: float = 0.0, pressure: str = "air_equivalent"):
        self.plant, self.map = plant, control_map
        if pressure not in PRESSURE_CHOICES:
            raise ValueError(f"px4 pressure must be one of {', '.join(PRESSURE_CHOICES)}, "
                             f"got {pressure!r}")
        self.water_pressure = pressure == "water"
        self.period_us = int(sensor_period_us)
        self.dt = self.period_us * 1e-6
        if origin is not None:
            plant.gnss.origin = origin
        self.origin = plant.gnss.origin
        self.gps_every = max(1, round(plant.gnss_period / self.dt))
        sigma = np.sqrt(np.diag(plant.gnss.position_covariance))
        self._eph, self._epv = (min(65534, int(round(100 * v))) for v in (sigma[0], sigma[2]))
        self.boot_wait, self.silence_timeout = float(boot_wait), float(silence_timeout)
        self.gt_interval_us = 0      # HIL_STATE_QUATERNION interval PX4 asked for (0: none)
        self._gt_next_us = 0
        # ODOMETRY for PX4's external-vision input (its UUV defaults fuse vision, not GPS)
        self.odom_every = (max(1, round(1.0 / (odometry_rate * self.dt)))
                           if odometry_rate > 0 else 0)
        self.status = Px4LinkStatus()
        self.guard = OutputGuard(control_map, self.status)
        self.server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.server.bind((host, port))
        self.server.listen(1)
        self.address = self.server.getsockname()
        self.mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=51)
        self.mav.robust_parsing = True
        # the messages sent every frame, packed as pymavlink packs them (mavlink_frames.py)
        self._packers = {name: FramePacker(self.mav, mavlink, name) for name in
                         ("HIL_SENSOR", "HIL_GPS", "HIL_STATE_QUATERNION", "ODOMETRY")}
        self._answer = FrameDecoder(self.mav, mavlink, "HIL_ACTUATOR_CONTROLS")
        self.conn, self._conn_timeout = None, None
        self._cmd = [0.0] * plant.n_thrusters       # normalised thruster commands
        self._thr_dir = np.asarray(control_map.thruster_direction, dtype=float).tolist()
        self._fins = np.zeros(plant.n_fins) if plant.n_fins else None
        plant.set_sample_period(self.dt)

    # ------------------------------------------------------------------------- serving
    def serve(self, duration=None, should_stop=None, on_frame=None) -> Px4LinkStatus:
        """Accept PX4 (again after a disconnect) and run lockstep until ``duration`` s of
        sim time or ``should_stop()``; ``on_frame(link)`` after every physics step."""
        stop = should_stop or (lambda: False)
        connections = 0
        while not stop() and not (duration is not None and self.plant.t >= duration - 1e-9):
            self.server.settimeout(0.1)
            try:
                conn, _ = self.server.accept()
            except socket.timeout:
                continue
            if connections:
                self.plant.reset()
                self.status.restarts += 1
            connections += 1
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self.conn, self._conn_timeout = conn, None
            self._run_connection(duration, stop, on_frame)
            conn.close()
            self.conn = None
        self.status.state = "stopped"
        return self.status

    def close(self) -> None:
        self.status.state = "stopped"
        self.server.close()

    def _run_connection(self, duration, stop, on_frame) -> None:
        st = self.status
        st.state, self._booting, self.gt_interval_us = "booting", True, 0
        self._cmd = [0.0] * self.plant.n_thrusters
        if self._fins is not None:
            self._fins[:] = 0.0
        self.guard.reset()
        frame = 0

        def running():
            return not stop() and not (duration is not None
                                       and self.plant.t >= duration - 1e-9)
        if not running():
            return
        t_us = self._send_frame(frame)
        while True:
            answer = self._await_answer(t_us, stop)
            if answer is None:       # disconnected or told to stop
                return
            if not answer:
                st.unanswered += 1
            self.plant.step(self.dt, self._cmd, "normalized", self._fins)
            st.frames += 1
            frame += 1
            more = running()
            if more:   # the next frame first: PX4 works on it while on_frame publishes the
                t_us = self._send_frame(frame)   # samples it was just sent (plant.taken)
            if on_frame is not None:
                on_frame(self)
            if not more:
                return

    def _await_answer(self, t_us: int, stop):
        """True: PX4 answered this frame; False: boot frame left unanswered; None: gone."""
        st = self.status
        start = time.monotonic()
        while not stop():
            timeout = self.boot_wait if self._booting else 0.1
            if timeout != self._conn_timeout:   # a syscall (and a GIL release) each call
                self.conn.settimeout(timeout)
                self._conn_timeout = timeout
            try:
                data = self.conn.recv(65536)
            except socket.timeout:
                if self._booting:
                    return False
                if time.monotonic() - start > self.silence_timeout:
                    st.state = "paused"
                continue
            except OSError:
                data = b""
            if not data:
                st.state = "listening"
                return None
            if self._handle_bytes(data, t_us):
                self._booting = False
                st.answered += 1
                st.state = "running"
                return True
        return None

    # ------------------------------------------------------------------------- receiving
    def _handle_bytes(self, data: bytes, t_us: int) -> bool:
        """Parse PX4's bytes; True when they hold the answer to the frame at ``t_us``."""
        answer = self._answer.fields(data)   # one clean answer frame: the fast path
        if answer is not None:
            if answer["time_usec"] == t_us:
                self._apply_controls(answer["controls"], answer["mode"])
                return True
            self.status.stale_answers += 1
            return False
        try:
            msgs = self.mav.parse_buffer(data) or []
        except mavlink.MAVError:
            self.status.bad_packets += 1
            return False
        answered = False
        for m in msgs:
            kind = m.get_type()
            if kind == "HIL_ACTUATOR_CONTROLS":
                if m.time_usec == t_us:
                    self._apply_controls(m.controls, m.mode)
                    answered = True
                else:
                    self.status.stale_answers += 1
            elif kind == "HEARTBEAT":
                self.status.armed = bool(m.base_mode & MODE_ARMED)
                self.guard.heartbeat(m.type, m.autopilot)
            elif kind == "COMMAND_LONG" and m.command == 511:
                if int(m.param1) == MSG_HIL_STATE_QUATERNION:
                    # param2: interval [us]; 0 = the default (PX4 asks 5000); < 0 = stop
                    self.gt_interval_us = 0 if m.param2 < 0 else int(m.param2 or 5000)
                    self._gt_next_us = 0
            elif kind == "BAD_DATA":
                self.status.bad_packets += 1
        return answered

    def _apply_controls(self, controls, mode: int) -> None:
        """HIL_ACTUATOR_CONTROLS ``controls`` (16) and ``mode`` -> the next step's commands:
        the guard's outputs times the map's direction, clipped to [-1, 1] (on floats, as
        np.clip does it)."""
        armed = bool(mode & MODE_ARMED)
        self.status.armed = armed
        out = self.guard.outputs(controls, armed)
        n = self.plant.n_thrusters
        self._cmd = [min(max(v * d, -1.0), 1.0) for v, d in zip(out[:n], self._thr_dir)]
        if self._fins is not None:
            self._fins[:] = 0.0
            used = np.flatnonzero(self.map.fin_channel >= 0)
            v = np.clip(np.array(out[n:]) * self.map.fin_direction[used], -1.0, 1.0)
            self._fins[used] = v * self.plant.fin_limits[used]

    # ------------------------------------------------------------------------- sending
    def _send_frame(self, frame: int) -> int:
        """Send frame ``frame`` (sampled now, stamped sim time + one period); its time_usec."""
        t_us = int(round(self.plant.t * 1e6)) + self.period_us
        plant = self.plant
        f, w = plant.imu_sample()
        mag = plant.magnetic_field_gauss().tolist()
        p_pa = plant.pressure_pa()
        depth = (p_pa - plant.depth_meter.p_atm) / plant.depth_meter.rho_g
        altitude = self.origin.alt_m - depth
        if not self.water_pressure:
            p_pa = air_equivalent_pressure_pa(altitude)
        out = [self._packers["HIL_SENSOR"].pack(t_us, *f, *w, *mag,
                                                p_pa / 100.0, 0.0, altitude,
                                                plant.config.water_temperature, FIELDS_ALL, 0)]
        if frame % self.gps_every == 0:
            fix = plant.gnss_sample()
            if fix.fix:
                out.append(self._gps(t_us, fix))
        ground_truth = self._ground_truth_due(t_us)
        odometry = self.odom_every and frame % self.odom_every == 0
        if ground_truth or odometry:
            pos, vel, quat, rates = plant.kinematics()
            if ground_truth:
                out.append(self._ground_truth(t_us, pos, vel, quat, rates, f))
            if odometry:
                out.append(self._odometry(t_us, pos, quat, rates))
        self.conn.sendall(b"".join(out))
        return t_us

    def _ground_truth_due(self, t_us: int) -> bool:
        """HIL_STATE_QUATERNION at PX4's interval on average (frames are sensor periods)."""
        if not self.gt_interval_us or t_us < self._gt_next_us:
            return False
        self._gt_next_us += self.gt_interval_us
        if self._gt_next_us <= t_us:
            self._gt_next_us = t_us + self.gt_interval_us
        return True

    def _odometry(self, t_us, pos, quat, rates):
        """ODOMETRY (#331): true pose in MAV_FRAME_LOCAL_NED about the start, velocity and
        rates in MAV_FRAME_BODY_FRD, estimator VISION; covariances unknown (NaN first
        element), so PX4 uses its EKF2_EVP/EVV/EVA noise parameters."""
        unknown = [math.nan] + [0.0] * 20
        self.status.odometry_sent += 1
        return self._packers["ODOMETRY"].pack(t_us, mavlink.MAV_FRAME_LOCAL_NED,
                                        mavlink.MAV_FRAME_BODY_FRD, *pos, quat,
                                        *self.plant.body_velocity(), *rates,
                                        unknown, unknown, 0, mavlink.MAV_ESTIMATOR_TYPE_VISION,
                                        100)

    def _gps(self, t_us, fix):
        vel = fix.velocity_ned
        ground = math.hypot(vel[0], vel[1])
        cog = int(round(math.degrees(math.atan2(vel[1], vel[0])) * 100)) % 36000 \
            if ground > 0.05 else 65535
        self.status.gps_sent += 1
        return self._packers["HIL_GPS"].pack(t_us, 3, int(round(fix.lat_deg * 1e7)),
                                       int(round(fix.lon_deg * 1e7)),
                                       int(round(fix.alt_m * 1000)), self._eph, self._epv,
                                       int(round(ground * 100)), *(int(round(v * 100))
                                                                   for v in vel),
                                       cog, 10, 0, 0)

    def _ground_truth(self, t_us, pos, vel, quat, rates, f):
        lat, lon, alt = ned_to_geodetic(self.origin, pos)
        mg = [int(round(v / self.plant.config.gravity * 1000)) for v in f]
        return self._packers["HIL_STATE_QUATERNION"].pack(
            t_us, quat, rates[0], rates[1], rates[2], int(round(lat * 1e7)),
            int(round(lon * 1e7)), int(round(alt * 1000)), *(int(round(v * 100)) for v in vel),
            0, 0, *mg)
