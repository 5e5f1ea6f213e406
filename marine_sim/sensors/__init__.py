"""ROS-free sensor models (IMU, depth/pressure meter, odometry) with seeded noise.

Build them from a vehicle's ``sensors:`` section with :func:`marine_sim.sensors.config.parse_sensors`.
"""
from marine_sim.sensors.config import (DEPTH_FIELDS, IMU_FIELDS, ODOM_FIELDS, SENSOR_FIELDS,  # noqa: F401
                                       Mount, SensorConfig, parse_sensors)
from marine_sim.sensors.depth import DepthMeter, DepthSample  # noqa: F401
from marine_sim.sensors.imu import ImuModel, ImuSample, specific_force_body  # noqa: F401
from marine_sim.sensors.noise import NoiseProcess, NoiseSpec, make_rngs, quantise  # noqa: F401
from marine_sim.sensors.odometry import OdometryModel, OdomSample  # noqa: F401
