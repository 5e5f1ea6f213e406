"""The node's per-tick messages as CDR bytes, written in place into a template.

:class:`WirePacker` publishes what :class:`~marine_sim.ros.messages.Packer` (and the TF
broadcaster) build, without a message object per publication: rclpy converts a message object
field by field into C before serialising it (16 us for an Odometry with its two covariances),
while a ``bytes`` payload goes to the middleware as it is (about 1 us).  Each topic's template
is the zero-padded CDR of the slow path's own message (:class:`~marine_sim.ros.cdr.CdrTemplate`),
made on the first sample and again whenever a field that the fast path does not write changes
(a covariance: the same cache keys as the Packer's); per tick only the stamp and the measured
values are packed into it.  Frame conversions are the FrameSet's, as in the Packer, so the
bytes are those of the message built the slow way (tested field for field and byte for byte).
"""
from __future__ import annotations

from marine_sim.ros.cdr import CdrTemplate
from marine_sim.ros.messages import TWO_PI, Packer


def _sec_ns(t: float) -> tuple[int, int]:
    """Sim time [s] -> (sec, nanosec), rounded to the nanosecond as messages.stamp."""
    return divmod(int(round(t * 1e9)), 1_000_000_000)


class _Topic:
    """One template and its setter of the per-tick fields (remade from a slow-path message)."""

    __slots__ = ("paths", "tpl", "set", "key")

    def __init__(self, *paths: str):
        self.paths, self.tpl, self.set, self.key = paths, None, None, None

    def remake(self, msg, key=None) -> bytes:
        self.tpl = CdrTemplate(msg)
        present = [p for p in self.paths if any(k == p or k.startswith(p + ".")
                                                for k in self.tpl.fields)]
        self.set = self.tpl.setter(*present) if present else None
        self.key = key
        return self.tpl.data()


class WirePacker:
    """``pack_clock``, ``pack_odom``, ``pack_imu``, ``pack_pressure``, ``pack_depth``,
    ``pack_thrusters``, ``pack_fins`` and ``pack_tf`` as the Packer's (and TfBroadcaster's
    ``transform_msg``), returning the serialized message (bytes, padding zeroed).  ``pack_tf``
    of the arrays of the odometry sample just packed reuses its converted pose."""

    def __init__(self, packer: Packer, tf=None):
        self.slow, self.tf, self.frames = packer, tf, packer.frames
        self._clock = _Topic("clock")
        self._odom = _Topic("header.stamp", "pose.pose", "twist.twist")
        self._imu = _Topic("header.stamp", "orientation", "angular_velocity",
                           "linear_acceleration")
        self._pressure = _Topic("header.stamp", "fluid_pressure", "variance")
        self._depth = _Topic("header.stamp", "pose.pose.position.z")
        self._thrusters = _Topic("header.stamp", "velocity", "effort")
        self._fins = _Topic("header.stamp", "position")
        self._tf = _Topic("transforms.0.header.stamp", "transforms.0.transform")
        self._pose = (None, None, None)   # (odometry sample, position out, quaternion out)

    def pack_clock(self, t: float) -> bytes:
        c = self._clock
        if c.tpl is None:
            return c.remake(self.slow.pack_clock(t))
        c.set(*_sec_ns(t))
        return c.tpl.data()

    def pack_odom(self, t: float, s) -> bytes:
        o, f = self._odom, self.frames
        key = (tuple(s.variances), tuple(s.twist_variances))
        if o.tpl is None or key != o.key:
            return o.remake(self.slow.pack_odom(t, s), key)
        p, q = f.world_pos_out(s.position), f.quat_out(s.quaternion)
        self._pose = (s, p, q)          # /tf of the same sample reuses the conversions
        v, w = f.body_vec_out(s.linear), f.body_vec_out(s.angular)
        o.set(*_sec_ns(t), p[0], p[1], p[2], q[1], q[2], q[3], q[0],
              v[0], v[1], v[2], w[0], w[1], w[2])
        return o.tpl.data()

    def pack_imu(self, t: float, s) -> bytes:
        m, f = self._imu, self.frames
        key = (s.orientation_variance, s.gyro_variance, s.accel_variance)
        if m.tpl is None or key != m.key:
            return m.remake(self.slow.pack_imu(t, s), key)
        q, w = f.quat_out(s.quaternion), f.body_vec_out(s.angular_velocity)
        a = f.body_vec_out(s.specific_force)
        m.set(*_sec_ns(t), q[1], q[2], q[3], q[0], w[0], w[1], w[2], a[0], a[1], a[2])
        return m.tpl.data()

    def pack_pressure(self, t: float, s) -> bytes:
        m = self._pressure
        if m.tpl is None:
            return m.remake(self.slow.pack_pressure(t, s))
        m.set(*_sec_ns(t), float(s.pressure), float(s.pressure_variance))
        return m.tpl.data()

    def pack_depth(self, t: float, s) -> bytes:
        m = self._depth
        if m.tpl is None or s.depth_variance != m.key:
            return m.remake(self.slow.pack_depth(t, s), s.depth_variance)
        m.set(*_sec_ns(t), self.frames.depth_out(s.depth))
        return m.tpl.data()

    def pack_thrusters(self, t: float, propeller_speed_rev_s, thrust) -> bytes:
        m = self._thrusters
        if m.tpl is None:
            return m.remake(self.slow.pack_thrusters(t, propeller_speed_rev_s, thrust))
        m.set(*_sec_ns(t), *[float(x) * TWO_PI for x in propeller_speed_rev_s],
              *[float(x) for x in thrust])
        return m.tpl.data()

    def pack_fins(self, t: float, angles) -> bytes:
        m = self._fins
        if m.tpl is None:
            return m.remake(self.slow.pack_fins(t, angles))
        m.set(*_sec_ns(t), *[float(x) for x in angles])
        return m.tpl.data()

    def pack_tf(self, t: float, position_ned, quaternion_ned_frd) -> bytes:
        """/tf's world -> body TFMessage (needs the TfBroadcaster given at construction)."""
        m, f = self._tf, self.frames
        if m.tpl is None:
            return m.remake(self.tf.transform_msg(t, position_ned, quaternion_ned_frd))
        s, p, q = self._pose
        if s is None or s.position is not position_ned or s.quaternion is not quaternion_ned_frd:
            p, q = f.world_pos_out(position_ned), f.quat_out(quaternion_ned_frd)
        m.set(*_sec_ns(t), p[0], p[1], p[2], q[1], q[2], q[3], q[0])
        return m.tpl.data()
