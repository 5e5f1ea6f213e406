"""Test support: the run's process reaper, ROS helpers, vehicle-file factory, an slcan pty
wire, and independently written reference equations (PVS)."""
