"""docs/reference.md is generated from the tables (marine_sim.ros.reference) and current."""
from pathlib import Path

from marine_sim.ros import reference
from marine_sim.ros.allocator_node import SPECS as ALLOCATOR_SPECS
from marine_sim.ros.params import all_specs
from marine_sim.actuators.modes import MODES
from marine_sim.sensors.config import SENSOR_FIELDS, section_keys

ROOT = Path(__file__).resolve().parents[2]


def test_the_committed_reference_is_current():
    committed = (ROOT / "docs" / "reference.md").read_text()
    assert committed == reference.render(), \
        "docs/reference.md is stale: run `make reference` and commit it"


def test_the_reference_names_every_parameter_setting_and_mode():
    text = reference.render()
    rows = {line.split("|")[1].strip() for line in text.splitlines() if line.startswith("| `")}
    for s in all_specs():
        sensor, _, key = s.name.partition(".")
        assert f"`{key or sensor}`" in rows, s.name
    assert {f"`{s.name}`" for s in ALLOCATOR_SPECS} <= rows
    assert {f"`{m}`" for m in MODES} <= rows
    for sensor in SENSOR_FIELDS:
        assert f"### `{sensor}`" in text
        assert all(f"`{k}`" in text for k in section_keys(sensor))


def test_the_readme_points_to_the_reference():
    assert "docs/reference.md" in (ROOT / "README.md").read_text()
