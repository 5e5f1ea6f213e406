"""The shipped RViz config and Foxglove layout show the default topics of the simulator.

Checked against the topic table the node is built from (marine_sim.ros.topics, itself checked
against a running node by test_ros_node): every topic a display or panel reads exists with
the message type the display needs and QoS it can match (robot_description latched, the
depth sensor best effort), every field a plot reads exists on that message, and the frames
are the default convention's (REP-103: odom / base_link).
"""
import json
from pathlib import Path

import pytest
import yaml

from marine_sim.frames import frame_set
from marine_sim.ros import topics as T

ROOT = Path(__file__).resolve().parents[2]
RVIZ = ROOT / "config" / "ros" / "marine_sim.rviz"
FOXGLOVE = ROOT / "config" / "ros" / "foxglove_layout.json"
TABLE = {("/" + t.name if not t.name.startswith("/") else t.name): t
         for t in T.SIMULATOR_TICK + T.SIMULATOR_TF}
FRAMES = frame_set("enu")

# the rviz_default_plugins display classes and the message type each reads
RVIZ_TYPES = {"rviz_default_plugins/RobotModel": "std_msgs/String",
              "rviz_default_plugins/Odometry": "nav_msgs/Odometry",
              "rviz_default_plugins/PoseWithCovariance":
                  "geometry_msgs/PoseWithCovarianceStamped"}


def test_the_rviz_config_reads_the_default_topics_with_matching_qos():
    cfg = yaml.safe_load(RVIZ.read_text())
    vm = cfg["Visualization Manager"]
    assert vm["Global Options"]["Fixed Frame"] == FRAMES.world
    assert vm["Views"]["Current"]["Target Frame"] == FRAMES.body
    shown = set()
    for d in vm["Displays"]:
        assert d["Class"].startswith("rviz_default_plugins/"), d["Class"]
        topic = d.get("Description Topic") or d.get("Topic")
        if topic is None:
            continue
        t = TABLE[topic["Value"]]
        assert RVIZ_TYPES[d["Class"]] == t.type, (d["Class"], t.type)
        latched = T.QOS[t.qos].startswith("reliable, transient local")
        assert (topic["Durability Policy"] == "Transient Local") == latched, t.name
        # a reliable subscription does not match a best-effort publisher
        if t.qos == "sensor":
            assert topic["Reliability Policy"] == "Best Effort", t.name
        shown.add(topic["Value"])
    assert {"Grid", "TF"} <= {d["Class"].split("/")[1] for d in vm["Displays"]}
    assert shown == {"/robot_description", "/odom", "/depth"}


def _field_exists(type_name: str, path: list[str]) -> bool:
    """Whether the message path (fields, ``name[i]`` for an array element) exists."""
    msg = T.msg_class(type_name)
    for part in path:
        name, _, index = part.partition("[")
        fields = msg.get_fields_and_field_types()
        if name not in fields:
            return False
        ftype = fields[name]
        if index:
            if not ftype.startswith("sequence<") and "[" not in ftype:
                return False
            ftype = ftype.split("<", 1)[-1].rstrip(">").split("[")[0]
        if "/" in ftype:
            pkg, sub = ftype.split("/")
            msg = T.msg_class(f"{pkg}/{sub}")
        else:
            msg = None
    return True


def test_the_foxglove_layout_reads_existing_topics_and_fields():
    pytest.importorskip("rclpy")
    lay = json.loads(FOXGLOVE.read_text())
    panels = lay["configById"]

    def leaves(node):
        if isinstance(node, str):
            return [node]
        return leaves(node["first"]) + leaves(node["second"])
    assert sorted(leaves(lay["layout"])) == sorted(panels)   # every panel placed, once
    three_d = panels["3D!vehicle"]
    assert three_d["followTf"] == FRAMES.body
    assert three_d["layers"]["grid"]["frameId"] == FRAMES.world
    assert set(three_d["topics"]) <= set(TABLE)
    paths = [p["value"] for k, v in panels.items() if k.startswith("Plot!")
             for p in v["paths"]]
    assert paths
    for p in paths:
        topic, *fields = p.split(".")
        assert topic in TABLE, p
        assert _field_exists(TABLE[topic].type, fields), p
    assert panels["RawMessages!diagnostics"]["topicPath"] in TABLE
    thrust = [p for p in paths if p.startswith("/thrusters/state.effort")]
    from marine_sim.vehicle.file import load_vehicle
    assert len(thrust) == load_vehicle("uris").actuators.n_thrusters   # the default vehicle


def test_the_viewer_configs_install_with_the_package_and_are_documented():
    setup = (ROOT / "setup.py").read_text()
    assert 'glob("config/ros/*")' in setup
    ros_md = (ROOT / "docs" / "ros.md").read_text()
    assert "config/ros/marine_sim.rviz" in ros_md and "config/ros/foxglove_layout.json" in ros_md
