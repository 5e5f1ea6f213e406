"""docs/reference.md is generated from the tables (marine_sim.ros.reference) and current."""
from pathlib import Path

import pytest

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


def test_the_reference_lists_every_topic_of_both_nodes():
    from marine_sim.ros import topics as T

    text = reference.render()
    for t in (T.SIMULATOR_TICK + T.SIMULATOR_TF + T.SIMULATOR_INPUTS + T.ALLOCATOR_OUTPUTS
              + T.ALLOCATOR_INPUTS):
        assert f"| `{t.name}` | `{t.type}` |" in text, t.name
        assert t.qos in T.QOS, t.name


def test_the_topic_frames_are_the_ones_the_packers_stamp():
    """Each published topic's frame template, filled with the FrameSet ids, is the header
    frame_id (and child frame) of the message the node's packer fills."""
    pytest.importorskip("sensor_msgs")
    from marine_sim.frames import frame_set
    from marine_sim.ros.messages import NavPacker
    from marine_sim.ros.serialise import FastPacker
    from marine_sim.ros.topics import SIMULATOR_TICK

    nav_attr = {"dvl": "dvl", "dvl_altitude": "dvl_altitude", "altimeter": "range",
                "gnss": "fix", "gnss_velocity": "gnss_velocity", "magnetometer": "mag",
                "wave_elevation": "wave"}
    for convention in ("enu", "ned"):
        ids = reference.frame_ids(convention)
        frames = frame_set(convention)
        fast, nav = FastPacker(frames).prototypes, NavPacker(frames, ())
        for t in SIMULATOR_TICK:
            if t.key in ("clock", "diagnostics"):       # no header frame
                assert not t.frame, t.key
                continue
            msg = fast[t.key] if t.key in fast else getattr(nav, nav_attr[t.key])
            stamped = msg.header.frame_id
            if getattr(msg, "child_frame_id", ""):
                stamped += f", child {msg.child_frame_id}"
            assert t.frame.format(**ids) == stamped, (convention, t.key)
