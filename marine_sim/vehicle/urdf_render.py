"""A headless picture of a URDF (matplotlib, no ROS, no display): what RViz's RobotModel shows.

    python -m marine_sim.vehicle.urdf_render uris docs/images/uris_urdf.png

Reads the URDF text (as ``robot_description`` publishes it), places every link through its
chain of fixed joints, and draws each visual (box, cylinder, sphere) with its material colour
in the root link's frame, from two viewpoints: above the port bow and straight down. For the
REP-103 (FLU) URDF of :func:`marine_sim.vehicle.urdf.urdf_for_vehicle` the axes are x forward,
y to port, z up.
"""
from __future__ import annotations

import math
import sys
import xml.etree.ElementTree as ET

import numpy as np

from marine_sim.plotting import pyplot


def _floats(text: str | None, n: int, default: float = 0.0) -> np.ndarray:
    return np.array([float(x) for x in text.split()]) if text else np.full(n, default)


def rpy_matrix(rpy) -> np.ndarray:
    """URDF rpy (fixed-axis roll about x, pitch about y, yaw about z) -> rotation matrix."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), \
        math.cos(y), math.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _origin(el) -> tuple[np.ndarray, np.ndarray]:
    o = el.find("origin") if el is not None else None
    if o is None:
        return np.zeros(3), np.eye(3)
    return _floats(o.get("xyz"), 3), rpy_matrix(_floats(o.get("rpy"), 3))


def visuals(urdf: str) -> list[dict]:
    """Every visual of every link in the root link's frame: {link, kind, size (box: edges;
    cylinder: radius, length; sphere: radius), position (3,), rotation (3, 3), rgba}."""
    root = ET.fromstring(urdf)
    colours = {m.get("name"): _floats(m.find("color").get("rgba"), 4, 1.0)
               for m in root.findall("material") if m.find("color") is not None}
    parent = {j.find("child").get("link"): (j.find("parent").get("link"), *_origin(j))
              for j in root.findall("joint")}

    def pose(link):                     # link frame -> root frame
        if link not in parent:
            return np.zeros(3), np.eye(3)
        up, t, r = parent[link]
        pt, pr = pose(up)
        return pt + pr @ t, pr @ r

    out = []
    for link in root.findall("link"):
        lt, lr = pose(link.get("name"))
        for vis in link.findall("visual"):
            t, r = _origin(vis)
            geom = list(vis.find("geometry"))[0]
            if geom.tag == "box":
                size = tuple(_floats(geom.get("size"), 3))
            elif geom.tag == "cylinder":
                size = (float(geom.get("radius")), float(geom.get("length")))
            elif geom.tag == "sphere":
                size = (float(geom.get("radius")),)
            else:
                continue
            mat = vis.find("material")
            rgba = colours.get(mat.get("name") if mat is not None else "",
                               np.array([0.6, 0.6, 0.6, 1.0]))
            out.append(dict(link=link.get("name"), kind=geom.tag, size=size,
                            position=lt + lr @ t, rotation=lr @ r, rgba=tuple(rgba)))
    return out


def _surface(v: dict, n: int = 16):
    """(X, Y, Z) grids of a cylinder or sphere surface, or the 6 faces of a box (lists)."""
    if v["kind"] == "box":
        half = np.array(v["size"]) / 2
        c = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
        faces = [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4],
                 [1, 3, 7, 5]]
        pts = c @ v["rotation"].T + v["position"]
        return [[pts[i] for i in f] for f in faces]
    u = np.linspace(0, 2 * np.pi, n)
    if v["kind"] == "cylinder":
        radius, length = v["size"]
        h = np.linspace(-length / 2, length / 2, 2)
        U, H = np.meshgrid(u, h)
        local = np.stack([radius * np.cos(U), radius * np.sin(U), H], axis=-1)
    else:
        radius = v["size"][0]
        w = np.linspace(0, np.pi, n // 2)
        U, W = np.meshgrid(u, w)
        local = radius * np.stack([np.cos(U) * np.sin(W), np.sin(U) * np.sin(W), np.cos(W)],
                                  axis=-1)
    pts = local @ v["rotation"].T + v["position"]
    return pts[..., 0], pts[..., 1], pts[..., 2]


def render(urdf: str, path, title: str = "") -> int:
    """Draw ``urdf`` to the PNG ``path``; the number of visuals drawn."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    plt = pyplot()
    vis = visuals(urdf)
    fig = plt.figure(figsize=(11, 5))
    reach = max(max(np.max(np.abs(v["position"])) + max(v["size"]) for v in vis), 0.1) \
        if vis else 1.0
    for k, (elev, azim, name) in enumerate([(25, -130, "from above the port bow"),
                                            (90, -90, "from above (bow to the right)")]):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        for v in vis:
            s = _surface(v)
            if v["kind"] == "box":
                ax.add_collection3d(Poly3DCollection(s, facecolor=v["rgba"][:3],
                                                     alpha=v["rgba"][3] * 0.8,
                                                     edgecolor="k", linewidth=0.3))
            else:
                ax.plot_surface(*s, color=v["rgba"][:3], alpha=v["rgba"][3], linewidth=0,
                                shade=True)
        ax.set(xlim=(-reach, reach), ylim=(-reach, reach), zlim=(-reach, reach),
               xlabel="x forward [m]", ylabel="y port [m]", zlabel="z up [m]", title=name)
        ax.set_box_aspect((1, 1, 1))
        ax.view_init(elev=elev, azim=azim)
    fig.suptitle(title or ET.fromstring(urdf).get("name", ""))
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return len(vis)


def main(argv=None) -> int:
    from marine_sim.frames import frame_set
    from marine_sim.vehicle.file import load_vehicle
    from marine_sim.vehicle.urdf import urdf_for_vehicle

    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        print("usage: python -m marine_sim.vehicle.urdf_render VEHICLE OUT.png", file=sys.stderr)
        return 2
    veh = load_vehicle(args[0])
    n = render(urdf_for_vehicle(veh, frame_set("enu")), args[1],
               f"{veh.name}: robot_description (hull, thrusters with their thrust arrows "
               "in red, fins, sensors)")
    print(f"{args[1]}: {n} visuals")
    return 0


if __name__ == "__main__":
    sys.exit(main())
