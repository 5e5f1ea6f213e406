"""THE one frame-conversion module between the NED/FRD core and ROS (REP-103 / REP-145).

The core works in a North-East-Down world frame and a Forward-Right-Down body frame, with
quaternions ``(w, x, y, z)`` rotating body FRD vectors into world NED.  ROS users expect, by
default (REP-103/105), a world frame ``odom`` that is East-North-Up and a body frame
``base_link`` that is Forward-Left-Up.  ``frame_convention: ned`` publishes the core's own
frames under the REP-103 ``_ned`` suffix naming instead (``odom_ned`` / ``base_link_frd``).

The two constant rotations (both proper, det = +1, and both their own inverse):

* ``T_ENU_NED`` = [[0,1,0],[1,0,0],[0,0,-1]]: a NED vector -> ENU (x_e = y_n (east),
  y_e = x_n (north), z_e = -z_n (up)); a rotation by pi about (1, 1, 0)/sqrt(2), quaternion
  ``Q_ENU_NED`` = (0, 1/sqrt2, 1/sqrt2, 0).  (Not a roll by pi: that would put x on East.)
* ``T_FRD_FLU`` = diag(1, -1, -1): a rotation by pi about body x, quaternion (0, 1, 0, 0).

Orientation: R_enu_flu = T_ENU_NED @ R_ned_frd @ T_FRD_FLU, i.e.
q_enu_flu = Q_ENU_NED (x) q_ned_frd (x) Q_FRD_FLU.

Nothing outside this module converts frames or tests frame names.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from marine_sim.core.kinematics import canonical_quaternion as _canonical
from marine_sim.core.kinematics import (euler_to_quaternion, quaternion_multiply,  # noqa: F401
                                        quaternion_product, quaternion_to_euler,
                                        rotation_matrix)

T_ENU_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
T_FRD_FLU = np.diag([1.0, -1.0, -1.0])
_S = 1.0 / math.sqrt(2.0)
Q_ENU_NED = np.array([0.0, _S, _S, 0.0])
Q_FRD_FLU = np.array([0.0, 1.0, 0.0, 0.0])
_Q_ENU_NED_F = tuple(float(c) for c in Q_ENU_NED)
_Q_FRD_FLU_F = tuple(float(c) for c in Q_FRD_FLU)

CONVENTIONS = ("enu", "ned")


# --------------------------------------------------------------------------- conversions
def ned_to_enu(v) -> np.ndarray:
    """A world vector (position, velocity, force) NED -> ENU.  Its own inverse."""
    v = np.asarray(v, dtype=float)
    return np.array([v[1], v[0], -v[2]])


enu_to_ned = ned_to_enu


def frd_to_flu(v) -> np.ndarray:
    """A body vector (velocity, rate, force, moment, specific force) FRD -> FLU.
    Its own inverse."""
    v = np.asarray(v, dtype=float)
    return np.array([v[0], -v[1], -v[2]])


flu_to_frd = frd_to_flu


def quat_ned_frd_to_enu_flu(q) -> np.ndarray:
    """Orientation of body FRD in NED -> orientation of body FLU in ENU (w, x, y, z):
    Q_ENU_NED (x) q (x) Q_FRD_FLU, canonical.  The Hamilton products on Python floats
    (:func:`~marine_sim.core.kinematics.quaternion_product`, the bits of
    ``quaternion_multiply``; tested), because the node converts every IMU, odometry and /tf
    orientation and numpy scalar arithmetic costs several times more."""
    b = tuple(float(c) for c in np.asarray(q, dtype=float))
    return _canonical(np.array(quaternion_product(quaternion_product(_Q_ENU_NED_F, b),
                                                  _Q_FRD_FLU_F)))


def quat_enu_flu_to_ned_frd(q) -> np.ndarray:
    """Inverse of :func:`quat_ned_frd_to_enu_flu` (both constant rotations are involutions)."""
    return quat_ned_frd_to_enu_flu(q)


def wrench_frd_to_flu(tau6) -> np.ndarray:
    """Body wrench [X, Y, Z, K, M, N] FRD -> [Fx, Fy, Fz, Tx, Ty, Tz] FLU.  Its own inverse."""
    t = np.asarray(tau6, dtype=float)
    return np.array([t[0], -t[1], -t[2], t[3], -t[4], -t[5]])


wrench_flu_to_frd = wrench_frd_to_flu


def ned_cov_to_enu(c_ned) -> np.ndarray:
    """A 3x3 covariance of a world vector NED -> ENU (sensor_msgs/NavSatFix's order)."""
    c = np.asarray(c_ned, dtype=float).reshape(3, 3)
    return T_ENU_NED @ c @ T_ENU_NED.T


# --------------------------------------------------------------------------- frame sets
@dataclass(frozen=True)
class FrameSet:
    """Frame ids and converters for one ``frame_convention``.

    ``world``/``body`` are the published frame ids; ``imu`` the IMU sensor frame id.
    Every ``*_out`` method converts a core (NED/FRD) quantity to the published convention and
    every ``*_in`` method converts a received quantity to the core convention.

    ``origin`` (north, east, depth [m] in the core's NED world; None = the world origin):
    where the published world frame (a world file vehicle's ``<name>/odom``, REP-105) sits in
    the shared world frame, whose axes it keeps (so an IMU's earth-referenced orientation and
    the odometry agree): published positions are relative to it (:meth:`world_pos_out`,
    :meth:`depth_out`); :meth:`origin_transform_out` is the static transform to it.
    """

    convention: str
    world: str
    body: str
    imu: str
    depth: str
    prefix: str = ""
    origin: tuple | None = None

    @property
    def enu(self) -> bool:
        return self.convention == "enu"

    # world vectors
    def world_vec_out(self, v_ned) -> np.ndarray:
        return ned_to_enu(v_ned) if self.enu else np.asarray(v_ned, dtype=float).copy()

    def world_vec_in(self, v) -> np.ndarray:
        return enu_to_ned(v) if self.enu else np.asarray(v, dtype=float).copy()

    def world_pos_out(self, p_ned) -> np.ndarray:
        """A position NED [m] in the published world frame (relative to ``origin``)."""
        if self.origin is not None:
            o = self.origin
            p_ned = (float(p_ned[0]) - o[0], float(p_ned[1]) - o[1], float(p_ned[2]) - o[2])
        return self.world_vec_out(p_ned)

    def depth_out(self, depth: float) -> float:
        """The published world z of a depth [m] (up = minus depth for enu), from ``origin``."""
        if self.origin is not None:
            depth = float(depth) - self.origin[2]
        return -float(depth) if self.enu else float(depth)

    def origin_transform_out(self):
        """(translation [m], quaternion w, x, y, z) of the published world frame in the
        shared world frame (the same convention's axes): the static transform world ->
        ``world``."""
        return self.world_vec_out(self.origin or (0.0, 0.0, 0.0)), np.array([1.0, 0, 0, 0])

    def world_cov_out(self, c_ned) -> np.ndarray:
        """A 3x3 covariance of a world (NED) vector in the published world axes."""
        return ned_cov_to_enu(c_ned) if self.enu else np.asarray(c_ned, dtype=float).reshape(3, 3)

    # body vectors
    def body_vec_out(self, v_frd) -> np.ndarray:
        return frd_to_flu(v_frd) if self.enu else np.asarray(v_frd, dtype=float).copy()

    def body_vec_in(self, v) -> np.ndarray:
        return flu_to_frd(v) if self.enu else np.asarray(v, dtype=float).copy()

    def body_cov_out(self, c_frd) -> np.ndarray:
        """A 3x3 covariance of a body (or sensor FRD) vector in the published axes."""
        c = np.asarray(c_frd, dtype=float).reshape(3, 3)
        return T_FRD_FLU @ c @ T_FRD_FLU if self.enu else c.copy()

    def link(self, part: str) -> str:
        """Frame id of a mounted part (``dvl`` -> ``<prefix>dvl_link`` | ``..._link_frd``)."""
        return self.prefix + part + ("_link" if self.enu else "_link_frd")

    # orientation
    def quat_out(self, q_ned_frd) -> np.ndarray:
        return (quat_ned_frd_to_enu_flu(q_ned_frd) if self.enu
                else _canonical(np.asarray(q_ned_frd, dtype=float)))

    def quat_in(self, q) -> np.ndarray:
        return (quat_enu_flu_to_ned_frd(q) if self.enu
                else _canonical(np.asarray(q, dtype=float)))

    def wrench_in(self, force, torque, frame_id: str) -> np.ndarray:
        """A body wrench received in ``frame_id`` -> FRD [X, Y, Z, K, M, N].

        Accepted frames, matched exactly (never by substring): '' (= this convention's body
        frame), the FLU body frame ``<prefix>base_link`` and the FRD body frame
        ``<prefix>base_link_frd`` -- whichever convention is published.  Raises ValueError
        for any other frame id.
        """
        f = np.asarray(force, dtype=float)
        t = np.asarray(torque, dtype=float)
        flu_name, frd_name = body_frame_names(self.body)
        if frame_id == "":
            frame_id = self.body
        if frame_id == flu_name:
            return np.concatenate([flu_to_frd(f), flu_to_frd(t)])
        if frame_id == frd_name:
            return np.concatenate([f, t])
        raise ValueError(f"unsupported wrench frame_id {frame_id!r}; use '' or "
                         f"{flu_name!r} (FLU) or {frd_name!r} (FRD)")


def body_frame_names(body: str) -> tuple[str, str]:
    """(FLU name, FRD name) of the body frame pair that ``body`` belongs to."""
    if body.endswith("_frd"):
        return body[: -len("_frd")], body
    return body, body + "_frd"


AUTO_PREFIX = "auto"


def frame_prefix_for(prefix: str, namespace: str) -> str:
    """The frame-id prefix a node publishes with: ``prefix`` as given, except ``auto`` (the
    default), which is the node's namespace ("uris/" under /uris, "fleet/uris/" under
    /fleet/uris, none at the root), so two simulators in two namespaces never publish the
    same ``odom -> base_link`` on /tf."""
    if prefix != AUTO_PREFIX:
        return prefix
    ns = namespace.strip("/")
    return f"{ns}/" if ns else ""


def frame_set(convention: str, prefix: str = "", origin: tuple | None = None) -> FrameSet:
    """The frame ids of a convention: enu -> odom/base_link/imu_link; ned -> *_ned/*_frd;
    ``origin``: :class:`FrameSet`'s (a world file vehicle's start pose)."""
    if origin is not None:
        origin = tuple(float(c) for c in origin)
    if convention == "enu":
        return FrameSet("enu", prefix + "odom", prefix + "base_link", prefix + "imu_link",
                        prefix + "depth_link", prefix, origin)
    if convention == "ned":
        return FrameSet("ned", prefix + "odom_ned", prefix + "base_link_frd",
                        prefix + "imu_link_frd", prefix + "depth_link_frd", prefix, origin)
    raise ValueError(f"frame_convention must be one of {', '.join(CONVENTIONS)}; got "
                     f"{convention!r}")
