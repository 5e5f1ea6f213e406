"""Protocol peers that speak and parse like the programs on the far end (ArduPilot SITL JSON,
PX4 simulator_mavlink, ArduSub over MAVLink), checked against the real binaries' traces."""
