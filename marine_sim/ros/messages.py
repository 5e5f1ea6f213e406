"""The messages that are not on the per-tick fast path (:mod:`marine_sim.ros.serialise`):
the navigation sensors' (:class:`NavPacker`, one preallocated message per topic filled in
place: rclpy serialises on ``publish``, so reusing the object is safe), /diagnostics, and the
stamp rule every message follows.  All frame conversion goes through :mod:`marine_sim.frames`.
"""
from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from marine_sim.frames import FrameSet, ned_cov_to_enu


def stamp_ns(t: float) -> int:
    """Sim time [s] -> integer nanoseconds (rounded): every stamp and recording time."""
    return int(round(t * 1e9))


def stamp(t: float) -> Time:
    """Sim time [s] -> builtin_interfaces/Time (rounded to the nanosecond)."""
    sec, ns = divmod(stamp_ns(t), 1_000_000_000)
    return Time(sec=sec, nanosec=ns)


def _set_vec(dst, v) -> None:
    dst.x, dst.y, dst.z = float(v[0]), float(v[1]), float(v[2])


def diagnostics(t: float, name: str, hardware_id: str, level: int, message: str,
                values: dict) -> DiagnosticArray:
    arr = DiagnosticArray()
    arr.header.stamp = stamp(t)
    st = DiagnosticStatus(level=bytes([level]), name=name, message=message,
                          hardware_id=hardware_id)
    st.values = [KeyValue(key=str(k), value=str(v)) for k, v in values.items()]
    arr.status = [st]
    return arr


class NavPacker:
    """Messages of the navigation sensors (DVL, altimeter, GNSS, magnetometer), each in its
    part frame (the frame ids of /tf_static); sensor-frame vectors and covariances go through
    the FrameSet, NavSatFix covariances are ENU by the message's definition."""

    def __init__(self, frames: FrameSet, present, dvl=None):
        """``dvl``: the DvlModel (its altitude window and beam angle label dvl/altitude)."""
        from geometry_msgs.msg import PointStamped, TwistWithCovarianceStamped
        from sensor_msgs.msg import MagneticField, NavSatFix, NavSatStatus, Range

        self.frames, self.present = frames, frozenset(present)
        self.wave = PointStamped()
        self.wave.header.frame_id = frames.world
        self._status = NavSatStatus
        self.dvl = TwistWithCovarianceStamped()
        self.dvl.header.frame_id = frames.link("dvl")
        # the DVL's altitude, stamped like its twist: sensor_msgs/Range (REP-117 +-inf)
        self.dvl_altitude = Range()
        self.dvl_altitude.header.frame_id = frames.link("dvl")
        self.dvl_altitude.radiation_type = Range.ULTRASOUND
        if dvl is not None:
            self.dvl_altitude.min_range = float(dvl.min_altitude)
            self.dvl_altitude.max_range = float(dvl.max_altitude)
            self.dvl_altitude.field_of_view = float(2.0 * dvl.beam_angle)
        self.range = Range()
        self.range.header.frame_id = frames.link("altimeter")
        self.range.radiation_type = Range.ULTRASOUND
        self.fix = NavSatFix()
        self.fix.header.frame_id = frames.link("gnss")
        self.fix.status.service = NavSatStatus.SERVICE_GPS
        self._fix_type = NavSatFix
        self.gnss_velocity = TwistWithCovarianceStamped()
        # a local-level velocity over ground: the world frame's axes, not the antenna's
        self.gnss_velocity.header.frame_id = frames.world
        self.mag = MagneticField()
        self.mag.header.frame_id = frames.link("magnetometer")

    def pack_dvl(self, t: float, s):
        """DvlSample -> (twist in the DVL frame [m/s]: NaN without lock and a covariance of -1
        on the diagonal's first entry (unknown, REP-145 style); altitude as a Range [m]:
        +inf without bottom lock, REP-117's "nothing detected")."""
        m, f, a = self.dvl, self.frames, self.dvl_altitude
        m.header.stamp = a.header.stamp = stamp(t)
        _set_vec(m.twist.twist.linear, f.body_vec_out(s.velocity))
        cov = np.zeros((6, 6))
        cov[3:, 3:] = -1.0 * np.eye(3)           # no angular velocity from a DVL
        cov[:3, :3] = f.body_cov_out(s.covariance) if s.valid else -np.eye(3)
        m.twist.covariance = cov.ravel()
        a.range = float(s.altitude) if s.valid and math.isfinite(s.altitude) else math.inf
        a.variance = float(s.altitude_variance)
        return m, a

    def pack_wave(self, t: float, position_ned, elevation: float):
        """The sea surface above the vehicle: its horizontal position ``position_ned`` [m] at
        the wave ``elevation`` eta [m, up] (NED z = -eta), as a geometry_msgs/PointStamped in
        the world frame (ENU z = eta)."""
        m = self.wave
        m.header.stamp = stamp(t)
        _set_vec(m.point, self.frames.world_pos_out((position_ned[0], position_ned[1],
                                                     -elevation)))
        return m

    def pack_range(self, t: float, s):
        """RangeSample -> sensor_msgs/Range (+-inf out of range, REP-117)."""
        m = self.range
        m.header.stamp = stamp(t)
        m.range, m.min_range, m.max_range = float(s.range), float(s.min_range), \
            float(s.max_range)
        m.field_of_view = float(s.field_of_view)
        m.variance = float(s.variance)
        return m

    def pack_gnss(self, t: float, s):
        """GnssSample -> (NavSatFix, velocity over ground as TwistWithCovarianceStamped in the
        world frame's axes: ENU for odom, NED for odom_ned; None without a fix). Without a fix
        the position covariance is zero and of unknown type (NavSatFix's convention)."""
        m, v, f = self.fix, self.gnss_velocity, self.frames
        m.header.stamp = v.header.stamp = stamp(t)
        m.status.status = self._status.STATUS_FIX if s.fix else self._status.STATUS_NO_FIX
        m.latitude, m.longitude, m.altitude = float(s.lat_deg), float(s.lon_deg), \
            float(s.alt_m)
        if not s.fix:
            m.position_covariance = np.zeros(9)
            m.position_covariance_type = self._fix_type.COVARIANCE_TYPE_UNKNOWN
            return m, None
        m.position_covariance = ned_cov_to_enu(s.position_covariance).ravel()
        m.position_covariance_type = self._fix_type.COVARIANCE_TYPE_KNOWN
        _set_vec(v.twist.twist.linear, f.world_vec_out(s.velocity_ned))
        cov = -np.eye(6)
        cov[:3, :3] = f.world_cov_out(s.velocity_covariance)
        v.twist.covariance = cov.ravel()
        return m, v

    def pack_mag(self, t: float, s):
        """MagSample -> sensor_msgs/MagneticField [T] in the magnetometer frame."""
        m, f = self.mag, self.frames
        m.header.stamp = stamp(t)
        _set_vec(m.magnetic_field, f.body_vec_out(s.field))
        m.magnetic_field_covariance = f.body_cov_out(s.covariance).ravel()
        return m
