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
      dvl:                             # present only when the section is (also altimeter,
        position: [x, y, z]            # gnss, magnetometer); position/orientation as imu
        orientation: [roll, pitch, yaw]  # identity = DVL x forward, y right, z down (beams down)
        rate: 10                       # Hz; and any key of DVL_FIELDS
      altimeter:                       # range along the sensor x axis (sensor_msgs/Range):
        orientation: [0, -1.5708, 0]   # pitch -90 deg points it down
      gnss: {position: [x, y, z], origin_latitude: 63.44, ...}   # antenna; GNSS_FIELDS
      magnetometer:                    # MAG_FIELDS; the Earth field either as intensity [T],
        field_ned: [n, e, d]           # inclination, declination [rad] or as this NED vector [T]
                                       # or `field_model: dipole` (IGRF-13 2020 dipole at the
                                       # gnss origin: geodesy.dipole_field)

The ``*_FIELDS`` tables are the single list of sensor settings: the ROS node declares one
parameter per entry (``imu.accel_noise_density`` ...) whose default is the vehicle file's value,
else the built-in default below.  Built-in IMU defaults are the ADIS16448 set used by
uuv_simulator (uuv_sensor_ros_plugins ``urdf/imu_snippets.xacro`` and ``Common.hh``), *with
noise on* (uuv_simulator multiplies every draw by a ``noise_amplitude`` that defaults to 0);
the depth meter defaults are a Bar30-class (MS5837-30BA) sensor: 0.2 mbar = 20 Pa resolution.  Navigation-sensor defaults: a
Water Linked DVL A50 (docs.waterlinked.com: 0.05-50 m, 22.5 deg beams), a Blue Robotics Ping2
echo sounder (bluerobotics.com Ping technical guide: 100 m, 25 deg beam), a u-blox M8-class GNSS
(NEO-M8 datasheet: 2.5 m CEP, 0.05 m/s) at the geodetic origin 0 N 0 E, and the WMM-2025 field
there at 2025.5 (31.83 uT, inclination -30.19 deg, declination -3.95 deg).  Per-sample noise
figures that no datasheet gives are marked "assumed".
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from marine_sim.errors import VehicleFileError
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
_DEG = math.pi / 180.0
DVL_FIELDS = (
    Field("rate", 10.0, "Hz", "DVL publication rate (an integer divisor of `rate`)",
          0.1, RATE_MAX),
    Field("beam_angle", 22.5 * _DEG, "rad", "Janus beam angle from the DVL z axis", 1 * _DEG,
          60 * _DEG),
    Field("beam_azimuth", 45 * _DEG, "rad", "azimuth of beam 1 from the DVL x axis (towards y); "
          "the others follow at 90 deg steps", -math.pi, math.pi),
    Field("beam_velocity_noise", 0.005, "m/s", "per-beam std of the radial velocity (assumed)"),
    Field("beam_range_noise", 0.01, "m", "per-beam std of the slant range (assumed)"),
    Field("min_altitude", 0.05, "m", "bottom lock needs every beam's vertical range >= this"),
    Field("max_altitude", 50.0, "m", "bottom lock needs every beam's vertical range <= this"),
)
ALTIMETER_FIELDS = (
    Field("rate", 10.0, "Hz", "altimeter publication rate (an integer divisor of `rate`)",
          0.1, RATE_MAX),
    Field("min_range", 0.5, "m", "shortest measurable range"),
    Field("max_range", 100.0, "m", "longest measurable range"),
    Field("field_of_view", 25 * _DEG, "rad", "full beam width (reported, sensor_msgs/Range)",
          0.0, math.pi),
    Field("range_noise", 0.01, "m", "std of the range noise, constant part (assumed)"),
    Field("range_noise_fraction", 0.005, "-", "std of the range noise per metre of range "
          "(0.5 % of range: Ping resolution)", 0.0, 1.0),
)
GNSS_FIELDS = (
    Field("rate", 5.0, "Hz", "GNSS fix rate (an integer divisor of `rate`)", 0.1, RATE_MAX),
    Field("origin_latitude", 0.0, "deg", "WGS-84 latitude of the NED origin", -90.0, 90.0),
    Field("origin_longitude", 0.0, "deg", "WGS-84 longitude of the NED origin", -180.0, 180.0),
    Field("origin_altitude", 0.0, "m", "ellipsoidal height of the NED origin", -1e4, 1e5),
    Field("horizontal_noise", 2.12, "m", "per-axis std of north/east (2.5 m CEP / 1.1774)"),
    Field("vertical_noise", 3.2, "m", "std of the altitude (1.5 x horizontal, assumed)"),
    Field("velocity_noise", 0.05, "m/s", "per-axis std of the NED velocity"),
    Field("position_correlation_time", 0.0, "s", "Gauss-Markov correlation time of the "
          "position error (0 = white)"),
)
MAG_FIELDS = (
    Field("rate", 50.0, "Hz", "magnetometer publication rate (an integer divisor of `rate`)",
          0.1, RATE_MAX),
    Field("intensity", 31.8265e-6, "T", "Earth field magnitude at the origin", 0.0, 1e-3),
    Field("inclination", -30.1915 * _DEG, "rad", "Earth field dip below horizontal (+ down)",
          -math.pi / 2, math.pi / 2),
    Field("declination", -3.9546 * _DEG, "rad", "magnetic north east of true north",
          -math.pi, math.pi),
    Field("noise", 0.3e-6, "T", "per-axis std of the field noise (assumed)"),
    Field("hard_iron_x", 0.0, "T", "hard-iron bias on the sensor x axis", -1e-3, 1e-3),
    Field("hard_iron_y", 0.0, "T", "hard-iron bias on the sensor y axis", -1e-3, 1e-3),
    Field("hard_iron_z", 0.0, "T", "hard-iron bias on the sensor z axis", -1e-3, 1e-3),
)
SENSOR_FIELDS = {"imu": IMU_FIELDS, "depth": DEPTH_FIELDS, "odometry": ODOM_FIELDS,
                 "dvl": DVL_FIELDS, "altimeter": ALTIMETER_FIELDS, "gnss": GNSS_FIELDS,
                 "magnetometer": MAG_FIELDS}
_POSE = ("position", "orientation")
_MOUNTED = {"imu": _POSE, "depth": ("position",), "odometry": (), "dvl": _POSE,
            "altimeter": _POSE, "gnss": ("position",), "magnetometer": _POSE}
_EXTRA_KEYS = {"magnetometer": ("field_ned", "field_model")}
FIELD_MODELS = ("dipole",)
ALWAYS_PRESENT = frozenset({"imu", "depth", "odometry"})


@dataclass(frozen=True)
class Mount:
    """Sensor pose in the body: position [m, FRD] and orientation (w, x, y, z) sensor->body."""

    position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    quaternion: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))


@dataclass(frozen=True)
class SensorConfig:
    """Validated ``sensors:`` section: mounts and the per-sensor setting values.

    ``present``: the sensors the vehicle carries (imu, depth and odometry always; the navigation
    sensors when their section is in the file).  ``values`` holds every sensor's settings
    (defaults filled in) whether present or not, so that the ROS parameters exist for all.
    """

    imu_mount: Mount
    depth_mount: Mount
    values: Mapping[str, Mapping[str, float]]  # sensor -> key -> value (defaults filled in)
    mounts: Mapping[str, Mount] = field(default_factory=dict)
    present: frozenset = ALWAYS_PRESENT

    def get(self, sensor: str, key: str) -> float:
        return self.values[sensor][key]

    def has(self, sensor: str) -> bool:
        """Whether the vehicle carries ``sensor`` (its section is in the vehicle file)."""
        return sensor in self.present

    def mount(self, sensor: str) -> Mount:
        """The sensor's pose in the body (identity at the origin when not given)."""
        return self.mounts.get(sensor, Mount())


def _mount(sect: Mapping[str, Any], skey: str, source: str) -> Mount:
    pos = (vector(sect["position"], 3, join(skey, "position"), source)
           if "position" in sect else np.zeros(3))
    if "orientation" in sect:
        rpy = vector(sect["orientation"], 3, join(skey, "orientation"), source)
        quat = euler_to_quaternion(*rpy)
    else:
        quat = np.array([1.0, 0.0, 0.0, 0.0])
    return Mount(pos, quat)


def _field_ned_values(sect: Mapping[str, Any], skey: str, source: str) -> dict[str, float]:
    """``field_ned: [n, e, d]`` [T] -> intensity, inclination, declination (exclusive keys)."""
    key = join(skey, "field_ned")
    clash = [k for k in ("intensity", "inclination", "declination") if k in sect]
    if clash:
        raise VehicleFileError(source, key, "give either field_ned or intensity/inclination/"
                               f"declination, not both (also found: {', '.join(clash)})")
    n, e, d = vector(sect["field_ned"], 3, key, source)
    horizontal = math.hypot(n, e)
    total = math.hypot(horizontal, d)
    if not 0.0 < total <= 1e-3:
        raise VehicleFileError(source, key, f"field magnitude must be in (0, 1e-3] T (Earth: "
                               f"about 25e-6..65e-6 T), got {total:g} T")
    return {"intensity": total, "inclination": math.atan2(d, horizontal),
            "declination": math.atan2(e, n)}


def _field_model_values(sect: Mapping[str, Any], gnss: Mapping[str, float], skey: str,
                        source: str) -> dict[str, float]:
    """``field_model: dipole`` -> intensity, inclination, declination at the GNSS origin."""
    key = join(skey, "field_model")
    clash = [k for k in ("field_ned", "intensity", "inclination", "declination") if k in sect]
    if clash:
        raise VehicleFileError(source, key, "give the field one way: field_model, field_ned or "
                               f"intensity/inclination/declination (also found: "
                               f"{', '.join(clash)})")
    if sect["field_model"] not in FIELD_MODELS:
        raise VehicleFileError(source, key, f"must be one of {', '.join(FIELD_MODELS)}, got "
                               f"{sect['field_model']!r}")
    from marine_sim.sensors.geodesy import dipole_field

    total, inc, dec = dipole_field(gnss["origin_latitude"], gnss["origin_longitude"])
    return {"intensity": total, "inclination": inc, "declination": dec}


def mount_keys(sensor: str) -> tuple:
    """The mounting keys of a vehicle file's ``sensors.<sensor>`` section (position,
    orientation) and any keys besides its fields (the magnetometer's field_ned, field_model)."""
    return _MOUNTED[sensor] + _EXTRA_KEYS.get(sensor, ())


def section_keys(sensor: str) -> list:
    """Every key a vehicle file's ``sensors.<sensor>`` section may hold."""
    return [*_MOUNTED[sensor], *(f.key for f in SENSOR_FIELDS[sensor]),
            *_EXTRA_KEYS.get(sensor, ())]


def parse_sensors(raw: Any, source: str, key: str = "sensors") -> SensorConfig:
    """Validate a ``sensors:`` mapping (``{}``/None = all defaults); raises VehicleFileError."""
    raw = {} if raw is None else raw
    check_keys(raw, key, source, optional=list(SENSOR_FIELDS))
    values: dict[str, dict[str, float]] = {}
    mounts: dict[str, Mount] = {}
    for sensor, fields in SENSOR_FIELDS.items():
        sect = raw.get(sensor) or {}
        skey = join(key, sensor)
        check_keys(sect, skey, source, optional=section_keys(sensor))
        vals = {}
        for f in fields:
            if f.key in sect:
                vals[f.key] = number(sect[f.key], join(skey, f.key), source,
                                     minimum=f.minimum, maximum=f.maximum)
            else:
                vals[f.key] = f.default
        if "field_ned" in sect:
            vals.update(_field_ned_values(sect, skey, source))
        values[sensor] = vals
        mounts[sensor] = _mount(sect, skey, source)
    mag = raw.get("magnetometer") or {}
    if "field_model" in mag:
        values["magnetometer"].update(_field_model_values(mag, values["gnss"],
                                                          join(key, "magnetometer"), source))
    present = ALWAYS_PRESENT | frozenset(s for s in SENSOR_FIELDS if s in raw)
    return SensorConfig(mounts["imu"], mounts["depth"], values, mounts, present)
