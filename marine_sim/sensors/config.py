"""The vehicle file's ``sensors:`` section: mounting and default noise of each sensor.

Schema (every key optional; body frame FRD, metres and radians)::

    sensors:
      imu:
        position: [x, y, z]            # m, IMU origin in body FRD (lever arm)
        orientation: [roll, pitch, yaw]  # rad, ZYX, sensor axes relative to body FRD
        rate: 100                      # Hz; and any noise key of IMU_FIELDS below
      depth:
        position: [x, y, z]            # m, pressure port in body FRD
        rate: 10                       # Hz; and any key of DEPTH_FIELDS
      odometry:
        rate: 50                       # Hz; and any key of ODOM_FIELDS

The ``*_FIELDS`` tables are the single list of sensor settings: the ROS node declares one
parameter per entry (``imu.accel_noise_density`` ...) whose default is the vehicle file's value,
else the built-in default below.  Built-in IMU defaults are the ADIS16448 set used by
uuv_simulator (reference ros_conventions.md §4.3), *with noise on*; the depth meter defaults are a
Bar30-class (MS5837-30BA) sensor: 0.2 mbar = 20 Pa resolution.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from marine_sim.schema import check_keys, join, number, vector
from marine_sim.core.kinematics import euler_to_quaternion


@dataclass(frozen=True)
class Field:
    key: str
    default: float
    unit: str
    description: str
    minimum: float = 0.0
    maximum: float = 1e9


RATE_MAX = 10000.0

IMU_FIELDS = (
    Field("rate", 100.0, "Hz", "IMU publication rate (an integer divisor of `rate`)", 0.1, RATE_MAX),
    Field("accel_noise_density", 0.004, "m/s^2/sqrt(Hz)", "accelerometer white-noise density"),
    Field("accel_random_walk", 0.006, "m/s^3/sqrt(Hz)", "accelerometer bias random-walk density"),
    Field("accel_bias_correlation_time", 300.0, "s",
          "accelerometer bias Gauss-Markov correlation time (0 = pure random walk)"),
    Field("accel_turn_on_bias", 0.0, "m/s^2", "std of the accelerometer turn-on bias"),
    Field("accel_resolution", 0.0, "m/s^2", "accelerometer quantisation step (0 = off)"),
    Field("accel_range", 0.0, "m/s^2", "accelerometer saturation (0 = off)"),
    Field("gyro_noise_density", 3.394e-4, "rad/s/sqrt(Hz)", "gyro white-noise density"),
    Field("gyro_random_walk", 3.8785e-5, "rad/s^2/sqrt(Hz)", "gyro bias random-walk density"),
    Field("gyro_bias_correlation_time", 1000.0, "s",
          "gyro bias Gauss-Markov correlation time (0 = pure random walk)"),
    Field("gyro_turn_on_bias", 0.0, "rad/s", "std of the gyro turn-on bias"),
    Field("gyro_resolution", 0.0, "rad/s", "gyro quantisation step (0 = off)"),
    Field("gyro_range", 0.0, "rad/s", "gyro saturation (0 = off)"),
    Field("orientation_noise", 0.01, "rad", "per-axis std of the reported orientation error"),
)
DEPTH_FIELDS = (
    Field("rate", 10.0, "Hz", "pressure/depth publication rate (an integer divisor of `rate`)",
          0.1, RATE_MAX),
    Field("pressure_noise", 20.0, "Pa", "per-sample std of the pressure noise"),
    Field("pressure_resolution", 20.0, "Pa", "pressure quantisation step (0 = off)"),
    Field("pressure_bias", 0.0, "Pa", "constant pressure offset", -1e6, 1e6),
    Field("atmospheric_pressure", 101325.0, "Pa", "absolute pressure at the surface", 0.0, 2e5),
)
ODOM_FIELDS = (
    Field("rate", 50.0, "Hz", "odometry publication rate (an integer divisor of `rate`)",
          0.1, RATE_MAX),
    Field("position_noise", 0.0, "m", "per-axis std of the odometry position noise (0 = truth)"),
    Field("orientation_noise", 0.0, "rad", "per-axis std of the odometry attitude noise"),
    Field("velocity_noise", 0.0, "m/s", "per-axis std of the odometry linear-velocity noise"),
    Field("angular_velocity_noise", 0.0, "rad/s", "per-axis std of the odometry rate noise"),
)
SENSOR_FIELDS = {"imu": IMU_FIELDS, "depth": DEPTH_FIELDS, "odometry": ODOM_FIELDS}
_MOUNTED = {"imu": ("position", "orientation"), "depth": ("position",), "odometry": ()}


@dataclass(frozen=True)
class Mount:
    """Sensor pose in the body: position [m, FRD] and orientation (w, x, y, z) sensor->body."""

    position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    quaternion: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))


@dataclass(frozen=True)
class SensorConfig:
    """Validated ``sensors:`` section: mounts and the per-sensor setting values."""

    imu_mount: Mount
    depth_mount: Mount
    values: Mapping[str, Mapping[str, float]]  # sensor -> key -> value (defaults filled in)

    def get(self, sensor: str, key: str) -> float:
        return self.values[sensor][key]


def parse_sensors(raw: Any, source: str, key: str = "sensors") -> SensorConfig:
    """Validate a ``sensors:`` mapping (``{}``/None = all defaults); raises VehicleFileError."""
    raw = {} if raw is None else raw
    check_keys(raw, key, source, optional=list(SENSOR_FIELDS))
    values: dict[str, dict[str, float]] = {}
    mounts: dict[str, Mount] = {}
    for sensor, fields in SENSOR_FIELDS.items():
        sect = raw.get(sensor) or {}
        skey = join(key, sensor)
        check_keys(sect, skey, source, optional=list(_MOUNTED[sensor]) + [f.key for f in fields])
        vals = {}
        for f in fields:
            if f.key in sect:
                vals[f.key] = number(sect[f.key], join(skey, f.key), source,
                                     minimum=f.minimum, maximum=f.maximum)
            else:
                vals[f.key] = f.default
        values[sensor] = vals
        pos = (vector(sect["position"], 3, join(skey, "position"), source)
               if "position" in sect else np.zeros(3))
        if "orientation" in sect:
            rpy = vector(sect["orientation"], 3, join(skey, "orientation"), source)
            quat = euler_to_quaternion(*rpy)
        else:
            quat = np.array([1.0, 0.0, 0.0, 0.0])
        mounts[sensor] = Mount(pos, quat)
    return SensorConfig(mounts["imu"], mounts["depth"], values)
