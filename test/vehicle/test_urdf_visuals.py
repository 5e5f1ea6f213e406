"""What RViz shows of a vehicle (robot_description): recognisable from the vehicle file alone.

Checked on the URDF as a viewer reads it (every visual placed through its fixed joint, by
marine_sim.vehicle.urdf_render): each thruster's arrow points along the file's thrust
direction (in FLU), fins are plates along their chord and span, the hull has the file's
proportions; and the headless render draws every visual. Expected values come from the
vehicle files (directions, positions, dimensions), not from the URDF code.
"""
from pathlib import Path

import numpy as np
import pytest

from marine_sim.frames import frame_set
from marine_sim.vehicle.file import load_vehicle, shipped_vehicles
from marine_sim.vehicle.urdf import urdf_for_vehicle
from marine_sim.vehicle.urdf_render import render, visuals

ROOT = Path(__file__).resolve().parents[2]
FLU = np.array([1.0, -1.0, -1.0])      # FRD -> FLU: y and z flip


def _by_link(vehicle):
    out = {}
    for v in visuals(urdf_for_vehicle(vehicle, frame_set("enu"))):
        out.setdefault(v["link"], []).append(v)
    return out


@pytest.mark.parametrize("name", [n for n in shipped_vehicles()
                                  if load_vehicle(n).actuators.n_thrusters])
def test_each_thruster_arrow_points_along_its_thrust_from_its_mounting(name):
    veh = load_vehicle(name)
    links = _by_link(veh)
    for t in veh.raw["thrusters"]:
        duct, shaft, tip = links[f"thruster_{t['name']}_link"]
        assert (duct["kind"], shaft["kind"], tip["kind"]) == ("cylinder", "cylinder", "box")
        mount = np.asarray(t["position"], dtype=float) * FLU
        assert np.allclose(duct["position"], mount, atol=1e-9)
        d = np.asarray(t["direction"], dtype=float)
        d = d / np.linalg.norm(d) * FLU
        arrow = tip["position"] - duct["position"]
        assert np.linalg.norm(arrow) > duct["size"][0]          # longer than the duct radius
        assert np.allclose(arrow / np.linalg.norm(arrow), d, atol=1e-6), t["name"]
        assert np.allclose(duct["rotation"][:, 2], d, atol=1e-6) or \
            np.allclose(duct["rotation"][:, 2], -d, atol=1e-6)  # the duct's axis: the thrust


def test_fins_are_plates_along_their_chord_and_span():
    veh = load_vehicle("remus100")
    links = _by_link(veh)
    for f in veh.raw["fins"]:
        (plate,) = links[f"fin_{f['name']}_link"]
        chord, thick, span = plate["size"]
        assert span > chord > thick                              # a plate, spanwise longer
        assert chord * span == pytest.approx(f["area"], rel=1e-6)
        r = plate["rotation"]
        axis = np.asarray(f["axis"], dtype=float) * FLU
        assert abs(float(np.dot(r[:, 2], axis))) == pytest.approx(1.0)   # span along the axis
        assert abs(float(np.dot(r[:, 0], np.asarray(f["chord"]) * FLU))) == pytest.approx(1.0)


def test_a_box_hull_has_the_file_proportions_and_a_dome_at_the_bow():
    veh = load_vehicle("bluerov2_heavy")
    box, dome = _by_link(veh)["base_link"]
    assert box["kind"] == "box" and dome["kind"] == "sphere"
    assert box["size"][2] == pytest.approx(veh.raw["hydrostatics"]["height"])
    assert dome["position"][0] == pytest.approx(box["size"][0] / 2)       # at the bow, +x
    assert dome["position"][1] == dome["position"][2] == 0


@pytest.mark.parametrize("name", ["uris", "remus100"])
def test_the_headless_render_draws_every_visual(name, tmp_path):
    pytest.importorskip("matplotlib")
    import xml.etree.ElementTree as ET

    urdf = urdf_for_vehicle(load_vehicle(name), frame_set("enu"))
    out = tmp_path / "v.png"
    n = render(urdf, out)
    assert n == len(ET.fromstring(urdf).findall("link/visual"))
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 20000


def test_the_docs_show_the_render_of_the_default_vehicle():
    png = ROOT / "docs" / "images" / "uris_robot_description.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "images/uris_robot_description.png" in (ROOT / "docs" / "ros.md").read_text()
