"""marine_sim: a 6-DOF marine vehicle simulator (Fossen model), ROS-free core plus ROS 2 adapters."""
__version__ = "0.1.0"
