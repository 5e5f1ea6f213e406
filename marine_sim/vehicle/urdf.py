"""The vehicle as a URDF (``robot_description``) and its mounted parts as body-fixed poses.

ROS-free.  One list of *parts* -- each present sensor but odometry, each thruster, each fin --
with its mounting from the vehicle file (position [m] in body FRD, orientation as the unit
quaternion (w, x, y, z) rotating part-frame vectors into body FRD) feeds both the URDF (a fixed
joint per part) and the static transforms of ``marine_sim.ros.tf``, so RViz's RobotModel and
TF agree.  A thruster's frame has its x axis along the thrust direction (what uuv_simulator's
thruster-allocation matrix reads from TF); it is drawn as its duct and a red arrow along
that direction.  The hull is drawn to the file's proportions (a torpedo with nose and tail, a
box with a dome at the bow), a fin as a plate of its area along its chord and span.

Frame ids and the FRD -> published-convention conversion come from ``marine_sim.frames``.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from marine_sim.constants import GRAVITY, WATER_DENSITY
from marine_sim.frames import (Q_FRD_FLU, FrameSet, quaternion_multiply,
                               quaternion_to_euler)
from marine_sim.core.kinematics import canonical_quaternion, quaternion_from_rotation_vector

NOMINAL_WATER_DENSITY = WATER_DENSITY  # kg/m^3, only to size a hull the file gives no dimension of
SENSOR_BOX = 0.04               # m, edge of the cube drawn for a sensor
THRUSTER_DIAMETER = 0.08        # m, when the file gives no propeller diameter
# A thruster is drawn as its duct (a short cylinder of the propeller diameter, this fraction of
# it long) and an arrow along its thrust direction (the force on the hull): a shaft
# ARROW_LENGTH diameters long and ARROW_WIDTH of a diameter thick, with a box head.
DUCT_LENGTH = 0.5
ARROW_LENGTH = 1.5
ARROW_WIDTH = 0.12
FIN_ASPECT = 2.0                # span / chord of the plate drawn for a fin of the file's area
FIN_THICKNESS = 0.01            # m
TORPEDO_TAIL = 0.25             # fraction of a torpedo's length drawn as its tapered tail
_IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


@dataclass(frozen=True)
class Part:
    """A body-fixed part: ``name`` as in its frame id, ``kind`` sensor | thruster | fin."""

    name: str
    kind: str
    position: np.ndarray       # m, body FRD
    quaternion: np.ndarray     # (w, x, y, z), part frame -> body FRD
    size: float = 0.0          # m, thruster diameter (drawing only)
    visual: np.ndarray | None = None   # (w, x, y, z) part frame -> drawn plate (fins only)
    extent: tuple = ()         # m, (chord, span) of a fin's plate


@dataclass(frozen=True)
class HullShape:
    """Hull drawn as a box (length x beam x height along body x, y, z) or as a cylinder along
    body x (diameter = beam = height), centred on the body origin; metres."""

    kind: str
    length: float
    beam: float
    height: float


# --------------------------------------------------------------------------- frames
def part_frame_id(frames: FrameSet, part: str) -> str:
    """Frame id of the part ``part`` (``imu``, ``dvl``, ``thruster_t1``, ...) in ``frames``.

    imu and depth are the FrameSet's own ids; the others follow their pattern
    (``<prefix><part>_link`` for enu, ``<prefix><part>_link_frd`` for ned).
    """
    if part == "imu":
        return frames.imu
    if part == "depth":
        return frames.depth
    link = getattr(frames, "link", None)  # FrameSet.link(part) once frames.py provides it
    if link is not None:
        return link(part)
    cut = frames.imu.rindex("imu")
    return frames.imu[:cut] + part + frames.imu[cut + len("imu"):]


def mount_quat_out(frames: FrameSet, q_frd_part) -> np.ndarray:
    """A part's orientation (part axes -> body FRD) as published: FLU part axes -> body FLU
    for enu (R' = T_FRD_FLU R T_FRD_FLU), unchanged for ned.  (w, x, y, z), w >= 0."""
    q = np.asarray(q_frd_part, dtype=float)
    if frames.enu:
        q = quaternion_multiply(quaternion_multiply(Q_FRD_FLU, q), Q_FRD_FLU)
    return canonical_quaternion(q)


# --------------------------------------------------------------------------- parts
def _quat_x_to(direction) -> np.ndarray:
    """Shortest rotation taking the x axis onto the unit vector ``direction`` (FRD)."""
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    x = np.array([1.0, 0.0, 0.0])
    axis = np.cross(x, d)
    s, c = np.linalg.norm(axis), float(np.dot(x, d))
    if s < 1e-12:  # along +x, or exactly backwards: a half turn about z
        return _IDENTITY.copy() if c > 0 else np.array([0.0, 0.0, 0.0, 1.0])
    return quaternion_from_rotation_vector(axis / s * math.atan2(s, c))


def mounted_parts(vehicle) -> list[Part]:
    """Sensors (present ones, odometry excluded: it has no mounting), thrusters, fins."""
    parts = []
    cfg = vehicle.sensor_config
    if cfg is not None:
        for sensor in sorted(cfg.present - {"odometry"}):
            m = cfg.mount(sensor)
            parts.append(Part(sensor, "sensor", np.asarray(m.position, dtype=float),
                              np.asarray(m.quaternion, dtype=float)))
    for t in vehicle.actuators.thrusters:
        parts.append(Part("thruster_" + t.name, "thruster", np.asarray(t.position, dtype=float),
                          _quat_x_to(t.direction), t.diameter or THRUSTER_DIAMETER))
    for f in vehicle.actuators.fins:
        span = math.sqrt(FIN_ASPECT * f.area) if f.area > 0 else 0.1
        parts.append(Part("fin_" + f.name, "fin", np.asarray(f.position, dtype=float),
                          _IDENTITY.copy(), visual=_plate_quat(f.chord, f.axis),
                          extent=(span / FIN_ASPECT, span)))
    return parts


def _plate_quat(chord, axis) -> np.ndarray:
    """Rotation (FRD) taking x onto the fin's chord and z onto its rotation axis (the span):
    the plate of a rudder stands upright, that of a stern plane lies flat."""
    from marine_sim.core.kinematics import rotation_matrix

    c = np.asarray(chord, dtype=float) / np.linalg.norm(chord)
    a = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    q1 = _quat_x_to(c)
    z1 = rotation_matrix(q1)[:, 2]
    angle = math.atan2(float(np.dot(np.cross(z1, a), c)), float(np.dot(z1, a)))
    return quaternion_multiply(q1, quaternion_from_rotation_vector(np.array([angle, 0, 0])))


def hull_shape(vehicle, parts: list[Part] | None = None) -> HullShape:
    """The hull's drawn size from the vehicle file.

    length: ``cross_flow_drag.length``; height: ``hydrostatics.height``, else
    ``cross_flow_drag.draft``; beam: ``cross_flow_drag.beam``.  A submerged hull with a length
    and a height but no beam is a torpedo: a cylinder of that diameter.  A dimension the file
    does not give is the edge of a cube of the displaced volume (B / (rho g), else m / rho);
    a box is widened to enclose every actuator mounting.
    """
    hull = vehicle.hull
    raw_cf = (vehicle.raw or {}).get("cross_flow_drag") or {}
    length = hull.cross_flow.length if hull.cross_flow is not None else None
    height = hull.height or (hull.cross_flow.draft if hull.cross_flow is not None else None)
    beam = raw_cf.get("beam")
    if length and height and not beam and not vehicle.surface:
        return HullShape("cylinder", float(length), float(height), float(height))
    volume = hull.displaced_volume or (hull.buoyancy / (NOMINAL_WATER_DENSITY * GRAVITY)
                                       if hull.buoyancy else hull.mass / NOMINAL_WATER_DENSITY)
    cube = volume ** (1.0 / 3.0)
    dims = [float(v) if v else cube for v in (length, beam, height)]
    actuators = [p.position for p in (parts or mounted_parts(vehicle)) if p.kind != "sensor"]
    if actuators:
        extent = 2.0 * np.max(np.abs(np.array(actuators)), axis=0)
        dims = [max(d, float(e)) for d, e in zip(dims, extent)]
    return HullShape("box", *dims)


# --------------------------------------------------------------------------- URDF
def _fmt(values) -> str:
    return " ".join(f"{float(v) + 0.0:.9g}" for v in values)  # + 0.0: no "-0"


def _material(parent, name: str, rgba) -> None:
    ET.SubElement(ET.SubElement(parent, "material", name=name), "color", rgba=_fmt(rgba))


def _visual(link, geometry: str, rpy=(0.0, 0.0, 0.0), material: str = "", xyz=(0.0, 0.0, 0.0),
            **dims) -> None:
    vis = ET.SubElement(link, "visual")
    ET.SubElement(vis, "origin", xyz=_fmt(xyz), rpy=_fmt(rpy))
    ET.SubElement(ET.SubElement(vis, "geometry"), geometry,
                  **{k: (_fmt(v) if isinstance(v, (tuple, list)) else f"{v:.9g}")
                     for k, v in dims.items()})
    if material:
        ET.SubElement(vis, "material", name=material)


ALONG_X = (0.0, math.pi / 2, 0.0)   # URDF cylinders lie along z: pitch a quarter turn onto x


def _hull_link(robot, frames: FrameSet, shape: HullShape) -> None:
    """The hull, bow towards +x (the same in FLU and FRD): a torpedo as a hemispherical nose,
    a cylinder and a tail tapering in three steps over TORPEDO_TAIL of its length (the first
    visual is the main cylinder; together they span the file's length); a box hull with a
    dome at the bow so that its heading shows."""
    link = ET.SubElement(robot, "link", name=frames.body)
    L, r = shape.length, shape.beam / 2
    if shape.kind == "cylinder":
        r = min(r, L / 4)
        tail = TORPEDO_TAIL * L
        body = L - tail - r                          # from the tail's end to the nose sphere
        _visual(link, "cylinder", ALONG_X, "hull", xyz=(-L / 2 + tail + body / 2, 0, 0),
                radius=r, length=body)
        _visual(link, "sphere", material="hull", xyz=(L / 2 - r, 0, 0), radius=r)
        for k in range(3):                           # radius r -> r / 4 towards the stern
            _visual(link, "cylinder", ALONG_X, "hull",
                    xyz=(-L / 2 + tail * (2.5 - k) / 3, 0, 0),
                    radius=r * (1 - (k + 1) / 4), length=tail / 3)
    else:
        _visual(link, "box", material="hull", size=(L, shape.beam, shape.height))
        dome = min(shape.beam, shape.height) / 4
        _visual(link, "sphere", material="bow", xyz=(L / 2, 0, 0), radius=dome)


def _part_link(robot, frames: FrameSet, part: Part) -> None:
    name = part_frame_id(frames, part.name)
    link = ET.SubElement(robot, "link", name=name)
    if part.kind == "thruster":  # x is the thrust axis: the duct and the arrow along it
        d = part.size
        _visual(link, "cylinder", ALONG_X, "thruster", radius=d / 2, length=DUCT_LENGTH * d)
        shaft = ARROW_LENGTH * d
        _visual(link, "cylinder", ALONG_X, "thrust", xyz=(shaft / 2, 0, 0),
                radius=ARROW_WIDTH * d / 2, length=shaft)
        _visual(link, "box", material="thrust", xyz=(shaft, 0, 0),
                size=(ARROW_WIDTH * d * 2,) * 3)
    elif part.kind == "fin":
        rpy = quaternion_to_euler(mount_quat_out(frames, part.visual))
        _visual(link, "box", rpy, "fin", size=(part.extent[0], FIN_THICKNESS, part.extent[1]))
    else:
        _visual(link, "box", material="sensor", size=(SENSOR_BOX,) * 3)
    joint = ET.SubElement(robot, "joint", name=name + "_joint", type="fixed")
    ET.SubElement(joint, "parent", link=frames.body)
    ET.SubElement(joint, "child", link=name)
    rpy = quaternion_to_euler(mount_quat_out(frames, part.quaternion))  # ZYX = URDF rpy
    ET.SubElement(joint, "origin", xyz=_fmt(frames.body_vec_out(part.position)), rpy=_fmt(rpy))


def urdf_for_vehicle(vehicle, frames: FrameSet) -> str:
    """URDF text of ``vehicle``: the hull as the body link (``frames.body``) and a fixed-joint
    link per sensor, thruster and fin at its mounting, in the frames' convention (FLU for enu,
    FRD for ned); link names are the TF frame ids, so RViz's RobotModel shows it on /tf."""
    parts = mounted_parts(vehicle)
    robot = ET.Element("robot", name=vehicle.name)
    _material(robot, "hull", (0.95, 0.75, 0.1, 0.5))
    _material(robot, "bow", (0.9, 0.9, 0.9, 1.0))
    _material(robot, "thruster", (0.2, 0.2, 0.2, 1.0))
    _material(robot, "thrust", (0.85, 0.1, 0.1, 1.0))
    _material(robot, "fin", (0.3, 0.3, 0.8, 1.0))
    _material(robot, "sensor", (0.1, 0.7, 0.2, 1.0))
    _hull_link(robot, frames, hull_shape(vehicle, parts))
    for part in parts:
        _part_link(robot, frames, part)
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"
