"""Vehicle files: every shipped file loads; each class of mistake fails with one clear message
naming the file, the key and the fix."""
from __future__ import annotations

import numpy as np
import pytest

from marine_sim.errors import VehicleFileError
from marine_sim.vehicle.file import load_vehicle, shipped_vehicles
from support.vehicle_factory import write_vehicle


def test_the_four_seed_vehicles_are_shipped():
    assert {"uris", "bluerov2_heavy", "remus100", "otter"} <= set(shipped_vehicles())


@pytest.mark.parametrize("name", ["uris", "bluerov2_heavy", "remus100", "otter", "romeo"])
def test_shipped_vehicle_loads_by_name_and_by_path(name):
    veh = load_vehicle(name)
    assert veh.name == name
    again = load_vehicle(veh.source)
    np.testing.assert_array_equal(again.hull.mass_matrix, veh.hull.mass_matrix)
    eig = np.linalg.eigvalsh(veh.hull.mass_matrix)
    assert eig.min() > 0


def test_uris_matches_the_seed_table():
    hull = load_vehicle("uris").hull
    assert hull.mass == 30.0
    # identification means of Unit 02: 1/gamma = m + X_udot, alpha/gamma = X_u
    assert 1 / 0.0284 == pytest.approx(hull.mass + hull.added_mass[0, 0], rel=1e-3)
    assert 0.4697 / 0.0284 == pytest.approx(hull.linear_damping[0, 0], rel=1e-3)
    assert 1 / 0.5522 == pytest.approx(hull.inertia[2, 2] + hull.added_mass[5, 5], rel=1e-3)
    assert 1.3590 / 0.5522 == pytest.approx(hull.linear_damping[5, 5], rel=1e-3)


def test_shipped_file_values_are_read_only():
    hull = load_vehicle("uris").hull
    with pytest.raises(ValueError):
        hull.added_mass[0, 0] = 1.0


def _error(tmp_path, changes, **kw) -> VehicleFileError:
    path = write_vehicle(tmp_path, changes, **kw)
    with pytest.raises(VehicleFileError) as err:
        load_vehicle(path)
    assert str(path) in str(err.value)
    return err.value


def test_missing_key(tmp_path):
    err = _error(tmp_path, {"rigid_body": {"mass": None}})
    assert err.key == "rigid_body.mass" and "missing" in str(err)


def test_unknown_key_suggests_the_closest(tmp_path):
    err = _error(tmp_path, {"damping": {"lienar": [1] * 6}})
    assert err.key == "damping.lienar" and "did you mean `linear`" in str(err)
    err = _error(tmp_path, {"added_mas": [1] * 6})
    assert "did you mean `added_mass`" in str(err)


def test_wrong_shape(tmp_path):
    err = _error(tmp_path, {"added_mass": [1, 2, 3]})
    assert err.key == "added_mass" and "6 values" in str(err) and "6x6" in str(err)
    err = _error(tmp_path, {"rigid_body": {"center_of_gravity": [0, 0]}})
    assert err.key == "rigid_body.center_of_gravity"


def test_non_finite_number(tmp_path):
    err = _error(tmp_path, {"damping": {"linear": [1, 1, float("nan"), 1, 1, 1]}})
    assert err.key == "damping.linear" and "finite" in str(err)
    err = _error(tmp_path, {"rigid_body": {"mass": float("inf")}})
    assert err.key == "rigid_body.mass"


def test_not_a_number(tmp_path):
    err = _error(tmp_path, {"rigid_body": {"mass": "heavy"}})
    assert err.key == "rigid_body.mass" and "number" in str(err)


def test_negative_mass(tmp_path):
    err = _error(tmp_path, {"rigid_body": {"mass": -30.0}})
    assert err.key == "rigid_body.mass" and "> 0" in str(err)


def test_negative_coefficient_hints_at_sname_sign(tmp_path):
    err = _error(tmp_path, {"damping": {"linear": [-16, 16, 16, 0.5, 0.5, 2.5]}})
    assert "positive magnitudes" in str(err) and "minus sign" in str(err)


def test_mass_matrix_not_positive_definite(tmp_path):
    m_a = np.diag([5.0, 5, 5, 0.4, 0.4, 1.4])
    m_a[0, 4] = m_a[4, 0] = 40.0  # symmetric, but M_RB + M_A gets a negative eigenvalue
    err = _error(tmp_path, {"added_mass": m_a.tolist()})
    assert err.key == "added_mass" and "positive definite" in str(err)


def test_mass_matrix_not_symmetric(tmp_path):
    m_a = np.diag([5.0, 5, 5, 0.4, 0.4, 1.4])
    m_a[0, 1] = 1.0
    err = _error(tmp_path, {"added_mass": m_a.tolist()})
    assert "symmetric" in str(err)


def test_inertia_not_positive_definite(tmp_path):
    err = _error(tmp_path, {"rigid_body": {"inertia": [[1, 2, 0], [2, 1, 0], [0, 0, 1]]}})
    assert err.key == "rigid_body.inertia" and "positive definite" in str(err)


def test_surface_craft_needs_waterplane(tmp_path):
    err = _error(tmp_path, {"type": "surface"})
    assert err.key == "hydrostatics.waterplane_area"


def test_bad_type_suggests(tmp_path):
    err = _error(tmp_path, {"type": "submarine"})
    assert err.key == "type" and "submerged" in str(err)


def test_invalid_yaml_names_line(tmp_path):
    path = tmp_path / "broken.yaml"
    path.write_text("name: x\nrigid_body: {mass: 3\n  inertia: [1, 1, 1]\n")
    with pytest.raises(VehicleFileError) as err:
        load_vehicle(path)
    assert str(path) in str(err.value) and "line" in str(err.value)


def test_unknown_vehicle_name_suggests_shipped_ones():
    with pytest.raises(VehicleFileError) as err:
        load_vehicle("uriss")
    assert "did you mean `uris`" in str(err.value)


def test_missing_path():
    with pytest.raises(VehicleFileError) as err:
        load_vehicle("/nonexistent/vehicle.yaml")
    assert "no such vehicle file" in str(err.value)


def test_bad_sensor_section_fails_at_load_time(tmp_path):
    err = _error(tmp_path, {"sensors": {"imu": {"rat": 100.0}}})
    assert err.key.startswith("sensors.imu") and "did you mean `rate`" in str(err)
