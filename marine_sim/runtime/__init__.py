"""Actuation: command modes and units, limits, neutral, the command buffer, setpoints, and
the output-sink interface that the ``sim``, CAN and MAVLink backends implement."""
from marine_sim.runtime.sink import OutputSink, Setpoints, SimSink, ThrusterReport  # noqa: F401
