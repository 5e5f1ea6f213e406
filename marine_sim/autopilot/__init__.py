"""Autopilot-in-the-loop links (ROS-free): PX4 ``simulator_mavlink`` HIL over TCP and
ArduPilot SITL JSON over UDP, both in lockstep with a :class:`SimPlant`.

* :mod:`marine_sim.autopilot.plant`: the vehicle, its IMU / pressure / magnetometer;
* :mod:`marine_sim.autopilot.channel_map`: autopilot outputs -> thrusters and fins
  (``config/autopilot/<vehicle>.yaml``);
* :mod:`marine_sim.autopilot.ardupilot_json`, :mod:`marine_sim.autopilot.px4_hil`: the links;
* :mod:`marine_sim.cli.hil`: ``marine-sim hil VEHICLE --autopilot px4|ardupilot``.
"""
from marine_sim.autopilot.channel_map import ChannelMap, load_channel_map  # noqa: F401
from marine_sim.autopilot.plant import PlantConfig, SimPlant  # noqa: F401
