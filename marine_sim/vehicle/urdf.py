"""The vehicle as a URDF (``robot_description``) and its mounted parts as body-fixed poses.

ROS-free.  One list of *parts* -- each present sensor but odometry, each thruster, each fin --
with its mounting from the vehicle file (position [m] in body FRD, orientation as the unit
quaternion (w, x, y, z) rotating part-frame vectors into body FRD) feeds both the URDF (a fixed
joint per part) and the static transforms of ``marine_sim.ros.tf``, so RViz's RobotModel and
TF agree.  A thruster's frame has its x axis along the thrust direction (what uuv_simulator's
thruster-allocation matrix reads from TF).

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
THRUSTER_LENGTH = 0.08          # m, length of the cylinder drawn for a thruster
THRUSTER_DIAMETER = 0.08        # m, when the file gives no propeller diameter
FIN_SIZE = (0.10, 0.01, 0.06)   # m, plate drawn for a fin (chord, thickness, span)
_IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


@dataclass(frozen=True)
class Part:
    """A body-fixed part: ``name`` as in its frame id, ``kind`` sensor | thruster | fin."""

    name: str
    kind: str
    position: np.ndarray       # m, body FRD
    quaternion: np.ndarray     # (w, x, y, z), part frame -> body FRD
    size: float = 0.0          # m, thruster diameter (drawing only)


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
        parts.append(Part("fin_" + f.name, "fin", np.asarray(f.position, dtype=float),
                          _IDENTITY.copy()))
    return parts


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
    return " ".join(f"{float(v) + 0.0:.6g}" for v in values)  # + 0.0: no "-0"


def _material(parent, name: str, rgba) -> None:
    ET.SubElement(ET.SubElement(parent, "material", name=name), "color", rgba=_fmt(rgba))


def _visual(link, geometry: str, rpy=(0.0, 0.0, 0.0), material: str = "", **dims) -> None:
    vis = ET.SubElement(link, "visual")
    ET.SubElement(vis, "origin", xyz="0 0 0", rpy=_fmt(rpy))
    ET.SubElement(ET.SubElement(vis, "geometry"), geometry,
                  **{k: (_fmt(v) if isinstance(v, (tuple, list)) else f"{v:.6g}")
                     for k, v in dims.items()})
    if material:
        ET.SubElement(vis, "material", name=material)


def _hull_link(robot, frames: FrameSet, shape: HullShape) -> None:
    link = ET.SubElement(robot, "link", name=frames.body)
    if shape.kind == "cylinder":  # URDF cylinders lie along z: pitch a quarter turn onto x
        _visual(link, "cylinder", (0.0, math.pi / 2, 0.0), "hull",
                radius=shape.beam / 2, length=shape.length)
    else:  # a box is symmetric: the same size in FLU and FRD
        _visual(link, "box", material="hull", size=(shape.length, shape.beam, shape.height))


def _part_link(robot, frames: FrameSet, part: Part) -> None:
    name = part_frame_id(frames, part.name)
    link = ET.SubElement(robot, "link", name=name)
    if part.kind == "thruster":  # x is the thrust axis: lay the cylinder along it
        _visual(link, "cylinder", (0.0, math.pi / 2, 0.0), "thruster",
                radius=part.size / 2, length=THRUSTER_LENGTH)
    elif part.kind == "fin":
        _visual(link, "box", material="fin", size=FIN_SIZE)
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
    _material(robot, "hull", (0.95, 0.75, 0.1, 0.8))
    _material(robot, "thruster", (0.2, 0.2, 0.2, 1.0))
    _material(robot, "fin", (0.3, 0.3, 0.8, 1.0))
    _material(robot, "sensor", (0.1, 0.7, 0.2, 1.0))
    _hull_link(robot, frames, hull_shape(vehicle, parts))
    for part in parts:
        _part_link(robot, frames, part)
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"
