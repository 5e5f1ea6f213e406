"""Vehicle files: :mod:`.file` loads and validates a vehicle YAML file into a typed
:class:`~marine_sim.vehicle.file.Vehicle` (hull, actuators, sensors); :mod:`.urdf` writes the
vehicle's robot description (URDF) from the same data."""
