"""The one default of each physical constant of the environment (SI). Every default density,
gravity and air density in the package is one of these names; a run's own values travel in
its :class:`marine_sim.core.environment.Environment`.

GRAVITY is the simulator's g (9.81 m/s^2, the value every shipped vehicle file and figure was
made with); STANDARD_GRAVITY (9.80665 m/s^2, exact) is the kilogram-force's definition, a unit
conversion, not the environment's g.
"""

WATER_DENSITY = 1025.0      # kg/m^3, sea water
GRAVITY = 9.81              # m/s^2
AIR_DENSITY = 1.225         # kg/m^3, ISA sea level
STANDARD_GRAVITY = 9.80665  # m/s^2, kgf -> N (ISO 80000-3)

# The RK4 step of a Simulator, the CLI and the autopilot plant unless a run sets its own (the
# ROS node's default is one step per physics period, 1/rate: its parameter's documented 0).
DEFAULT_INTEGRATION_STEP = 1e-3   # s
# [Hz] the physics rate of a world (WorldConfig, ``marine-sim world``); the simulator node's is
# its ``rate`` parameter (500 Hz default)
DEFAULT_WORLD_RATE = 1000.0
