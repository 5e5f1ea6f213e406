"""The fast path: the simulator's per-tick topics as CDR bytes packed in place.

/clock, odom, /tf (world -> body), imu/data, pressure, depth, thrusters/state and fins/state go
out at up to the physics rate (times the real-time factor), so they are the one packer of
those topics and never a message object: rclpy converts a message object field by field into
C before serialising it, while a ``bytes`` payload goes to the middleware as it is.
``bench/bench_ros_serialise.py`` measures both in one run (each topic's :class:`FastPacker`
call beside rclpy's ``serialize_message`` and ``publish`` of the same message).

Each topic's template is the zero-padded CDR of its message definition with the parts that
never change filled in (frame ids, joint names, the number of thrusters and fins:
:class:`~marine_sim.ros.cdr.CdrTemplate`); per call only the stamp and the measured values are
packed into it, and a covariance only when its variances change.  Frame conversions are the
FrameSet's.  The bytes are rclpy's ``serialize_message`` of the same message, padding zeroed
(tested byte for byte).  The topics that are not on this path (the navigation sensors,
/diagnostics, /tf_static) are message objects: :mod:`marine_sim.ros.messages`.
"""
from __future__ import annotations

import math

import numpy as np

from marine_sim.frames import FrameSet
from marine_sim.ros.cdr import CdrTemplate
from marine_sim.ros.messages import stamp_ns

UNOBSERVED_VARIANCE = 1e6  # m^2 / rad^2 for the pose entries a depth message does not measure
_NS = 1_000_000_000


class _Topic:
    """One topic's template, its per-call setter and (optional) its covariance setter."""

    __slots__ = ("msg", "tpl", "set", "set_cov", "key")

    def __init__(self, msg, paths, cov_paths=()):
        self.msg = msg                  # the prototype: the message definition's fixed parts
        self.tpl = CdrTemplate(msg)
        self.set = self.tpl.setter(*paths)
        self.set_cov = self.tpl.setter(*cov_paths) if cov_paths else None
        self.key = None                 # the variances last written (None: none yet)


class FastClock:
    """/clock (rosgraph_msgs/Clock) as bytes: ``pack(t)``."""

    def __init__(self):
        from rosgraph_msgs.msg import Clock

        self._clock = _Topic(Clock(), ("clock",))

    @property
    def prototype(self):
        return self._clock.msg

    def pack(self, t: float) -> bytes:
        """Sim time ``t`` [s] -> the Clock message's CDR bytes."""
        c = self._clock
        c.set(*divmod(stamp_ns(t), _NS))
        return c.tpl.data()


class FastPacker:
    """The per-tick topics of one vehicle: each ``pack_*`` returns the message's CDR bytes.

    ``frames``: the vehicle's FrameSet (frame ids and conversions); ``thruster_names`` /
    ``fin_names``: the joint names of thrusters/state and fins/state (vehicle-file order);
    ``tf``: whether /tf is packed (it needs tf2_msgs).  ``prototypes`` holds each topic's
    message with its fixed parts, keyed like the topic table (``odom``, ``imu``, ...).
    """

    def __init__(self, frames: FrameSet, thruster_names=(), fin_names=(), tf: bool = False):
        from geometry_msgs.msg import PoseWithCovarianceStamped
        from nav_msgs.msg import Odometry
        from sensor_msgs.msg import FluidPressure, Imu, JointState

        self.frames = f = frames
        stamp = ("header.stamp",)
        odom = Odometry()
        odom.header.frame_id, odom.child_frame_id = f.world, f.body
        self._odom = _Topic(odom, stamp + ("pose.pose", "twist.twist"),
                            ("pose.covariance", "twist.covariance"))
        imu = Imu()
        imu.header.frame_id = f.imu
        self._imu = _Topic(imu, stamp + ("orientation", "angular_velocity", "linear_acceleration"),
                           ("orientation_covariance", "angular_velocity_covariance",
                            "linear_acceleration_covariance"))
        pressure = FluidPressure()
        pressure.header.frame_id = f.depth
        self._pressure = _Topic(pressure, stamp + ("fluid_pressure", "variance"))
        depth = PoseWithCovarianceStamped()
        depth.header.frame_id = f.world
        depth.pose.pose.orientation.w = 1.0
        self._depth = _Topic(depth, stamp + ("pose.pose.position.z",), ("pose.covariance",))
        n, m = len(thruster_names), len(fin_names)
        self._thrusters = _Topic(
            JointState(name=list(thruster_names), velocity=[0.0] * n, effort=[0.0] * n),
            stamp + (("velocity", "effort") if n else ()))
        self._fins = _Topic(JointState(name=list(fin_names), position=[0.0] * m),
                            stamp + (("position",) if m else ()))
        self._clock = FastClock()
        self.prototypes = {"clock": self._clock.prototype, "odom": odom, "imu": imu,
                           "pressure": pressure, "depth": depth,
                           "thrusters": self._thrusters.msg, "fins": self._fins.msg}
        self._tf = None
        if tf:
            from geometry_msgs.msg import TransformStamped
            from tf2_msgs.msg import TFMessage

            ts = TransformStamped()
            ts.header.frame_id, ts.child_frame_id = f.world, f.body
            self._tf = _Topic(TFMessage(transforms=[ts]),
                              ("transforms.0.header.stamp", "transforms.0.transform"))
            self.prototypes["tf"] = self._tf.msg
        self._pose = (None, None, None)   # (odometry sample, position out, quaternion out)

    def pack_clock(self, t: float) -> bytes:
        """rosgraph_msgs/Clock at sim time ``t`` [s]."""
        return self._clock.pack(t)

    def pack_odom(self, t: float, s) -> bytes:
        """OdomSample (NED/FRD) -> nav_msgs/Odometry: pose in the world frame, twist in the
        body frame, the sample's per-axis variances on the covariance diagonals."""
        o, f = self._odom, self.frames
        key = (tuple(s.variances), tuple(s.twist_variances))
        if key != o.key:   # per-axis equal variances are invariant under the axis swap
            o.set_cov(*np.diag(s.variances).ravel(), *np.diag(s.twist_variances).ravel())
            o.key = key
        p, q = f.world_pos_out(s.position), f.quat_out(s.quaternion)
        self._pose = (s, p, q)          # /tf of the same sample reuses the conversions
        v, w = f.body_vec_out(s.linear), f.body_vec_out(s.angular)
        o.set(*divmod(stamp_ns(t), _NS), p[0], p[1], p[2], q[1], q[2], q[3], q[0],
              v[0], v[1], v[2], w[0], w[1], w[2])
        return o.tpl.data()

    def pack_imu(self, t: float, s) -> bytes:
        """ImuSample (sensor FRD axes, orientation w.r.t. NED) -> REP-145 sensor_msgs/Imu."""
        m, f = self._imu, self.frames
        key = (s.orientation_variance, s.gyro_variance, s.accel_variance)
        if key != m.key:
            m.set_cov(*np.diag([s.orientation_variance] * 3).ravel(),
                      *np.diag([s.gyro_variance] * 3).ravel(),
                      *np.diag([s.accel_variance] * 3).ravel())
            m.key = key
        q, w = f.quat_out(s.quaternion), f.body_vec_out(s.angular_velocity)
        a = f.body_vec_out(s.specific_force)
        m.set(*divmod(stamp_ns(t), _NS), q[1], q[2], q[3], q[0], w[0], w[1], w[2],
              a[0], a[1], a[2])
        return m.tpl.data()

    def pack_pressure(self, t: float, s) -> bytes:
        """Absolute pressure [Pa] and its variance [Pa^2] (sensor_msgs/FluidPressure)."""
        m = self._pressure
        m.set(*divmod(stamp_ns(t), _NS), float(s.pressure), float(s.pressure_variance))
        return m.tpl.data()

    def pack_depth(self, t: float, s) -> bytes:
        """Depth as a z-only pose in the world frame: z = -depth (ENU) or +depth (NED); the
        entries it does not measure get UNOBSERVED_VARIANCE."""
        m = self._depth
        if s.depth_variance != m.key:
            cov = np.diag([UNOBSERVED_VARIANCE] * 6)
            cov[2, 2] = s.depth_variance
            m.set_cov(*cov.ravel())
            m.key = s.depth_variance
        m.set(*divmod(stamp_ns(t), _NS), self.frames.depth_out(s.depth))
        return m.tpl.data()

    def pack_thrusters(self, t: float, propeller_speed_rev_s, thrust) -> bytes:
        """velocity = propeller speed [rad/s], effort = thrust [N], per thruster."""
        self._thrusters.set(*divmod(stamp_ns(t), _NS),
                            *[float(x) * math.tau for x in propeller_speed_rev_s],
                            *[float(x) for x in thrust])
        return self._thrusters.tpl.data()

    def pack_fins(self, t: float, angles) -> bytes:
        """position = fin deflection [rad] (about the fin axis of the vehicle file)."""
        self._fins.set(*divmod(stamp_ns(t), _NS), *[float(x) for x in angles])
        return self._fins.tpl.data()

    def pack_tf(self, t: float, position_ned, quaternion_ned_frd) -> bytes:
        """/tf's world -> body tf2_msgs/TFMessage of a pose in the core frames (position [m]
        NED, attitude (w, x, y, z) body FRD -> NED); the arrays of the odometry sample just
        packed reuse its converted pose.  Needs ``tf=True`` at construction."""
        m, f = self._tf, self.frames
        s, p, q = self._pose
        if s is None or s.position is not position_ned or s.quaternion is not quaternion_ned_frd:
            p, q = f.world_pos_out(position_ned), f.quat_out(quaternion_ned_frd)
        m.set(*divmod(stamp_ns(t), _NS), p[0], p[1], p[2], q[1], q[2], q[3], q[0])
        return m.tpl.data()
