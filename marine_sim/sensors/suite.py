"""The vehicle's sensor set, built once from its ``sensors:`` settings, sampled at events.

:class:`SensorSuite` owns one model per sensor with seeded noise streams and samples those
that are due from the simulator's state (and its environment's seabed). The runner and the
autopilot links use it, so each sensor is modelled once.

IMU, depth and odometry always exist; the navigation sensors (DVL, altimeter, GNSS,
magnetometer) only where the vehicle file has their section (``SensorSuite.present``).  Their
noise streams come from a seed sequence of their own (:func:`nav_rngs`), so adding or removing
one never changes the IMU/depth/odometry noise of a seeded run.
"""
from __future__ import annotations

import numpy as np

from marine_sim.sensors.altimeter import AltimeterModel
from marine_sim.sensors.depth import DepthMeter
from marine_sim.sensors.dvl import DvlModel
from marine_sim.sensors.gnss import GnssModel
from marine_sim.sensors.imu import ImuModel
from marine_sim.sensors.magnetometer import MagnetometerModel
from marine_sim.sensors.noise import NoiseSpec, make_rngs
from marine_sim.sensors.odometry import OdometryModel

_NO_STATE = frozenset(("clock", "lockstep"))   # events that need no sensor or state sample
NAV_SENSORS = ("dvl", "altimeter", "gnss", "magnetometer")   # rng order of nav_rngs
# spawn key of the navigation sensors' seed sequence: a child index of the root seed that
# make_rngs(seed, n) never reaches (it spawns children 0 .. n-1)
_NAV_SPAWN_KEY = (0x4E4156,)


def nav_rngs(seed: int | None) -> dict:
    """{sensor: Generator} for :data:`NAV_SENSORS`, independent of ``make_rngs(seed, n)``'s
    streams (seed None or negative = OS entropy)."""
    entropy = None if seed is None or seed < 0 else int(seed)
    root = np.random.SeedSequence(entropy, spawn_key=_NAV_SPAWN_KEY)
    return {name: np.random.Generator(np.random.PCG64(child))
            for name, child in zip(NAV_SENSORS, root.spawn(len(NAV_SENSORS)))}


def imu_noise(settings, prefix: str) -> NoiseSpec:
    """The accelerometer (``accel``) or gyro (``gyro``) NoiseSpec of IMU settings."""
    return NoiseSpec(settings[f"{prefix}_noise_density"], settings[f"{prefix}_random_walk"],
                     settings[f"{prefix}_bias_correlation_time"],
                     settings[f"{prefix}_turn_on_bias"], settings[f"{prefix}_resolution"],
                     settings[f"{prefix}_range"])


class SensorSuite:
    """IMU, depth meter, odometry and the vehicle's navigation sensors.

    sensor_config: the vehicle's SensorConfig (mountings, file defaults); settings:
    {sensor: {key: value}} overriding them (e.g. ROS parameters), or None for the file's (a
    navigation sensor missing from ``settings`` takes the file's); events {name: every n
    physics steps} (the IMU's and GNSS's sample periods are their ``every`` / rate);
    seed None = random; rho [kg/m^3], gravity [m/s^2].  ``dvl``, ``altimeter``, ``gnss``,
    ``magnetometer``: the model, or None when the vehicle has no such sensor; ``present``:
    the names of the sensors it has (schedule only these).
    """

    def __init__(self, sensor_config, settings, events, rate: float, seed, rho: float,
                 gravity: float):
        s = settings or sensor_config.values
        rngs = make_rngs(seed, 6)
        imu_dt = events.get("imu", 1) / rate
        i = s["imu"]
        self.imu = ImuModel(sensor_config.imu_mount, imu_noise(i, "accel"), imu_noise(i, "gyro"),
                            i["orientation_noise"], imu_dt, rngs[0:3], gravity)
        d = s["depth"]
        self.depth = DepthMeter(sensor_config.depth_mount, noise=d["pressure_noise"],
                                resolution=d["pressure_resolution"], bias=d["pressure_bias"],
                                atmospheric_pressure=d["atmospheric_pressure"],
                                water_density=rho, gravity=gravity, rng=rngs[3])
        o = s["odometry"]
        self.odometry = OdometryModel(position_noise=o["position_noise"],
                                      orientation_noise=o["orientation_noise"],
                                      velocity_noise=o["velocity_noise"],
                                      angular_velocity_noise=o["angular_velocity_noise"],
                                      rng=rngs[4])
        self._build_navigation(sensor_config, s, events, rate, seed)

    def _build_navigation(self, sensor_config, settings, events, rate: float, seed) -> None:
        has = sensor_config.has
        rng = nav_rngs(seed)

        def values(name):
            return settings.get(name) or sensor_config.values[name]

        self.dvl = (DvlModel.from_values(values("dvl"), sensor_config.mount("dvl"), rng["dvl"])
                    if has("dvl") else None)
        self.altimeter = (AltimeterModel.from_values(values("altimeter"),
                                                     sensor_config.mount("altimeter"),
                                                     rng["altimeter"])
                          if has("altimeter") else None)
        self.gnss = (GnssModel.from_values(values("gnss"), sensor_config.mount("gnss"),
                                           events.get("gnss", 1) / rate, rng["gnss"])
                     if has("gnss") else None)
        self.magnetometer = (MagnetometerModel.from_values(values("magnetometer"),
                                                           sensor_config.mount("magnetometer"),
                                                           rng["magnetometer"])
                             if has("magnetometer") else None)
        self.present = frozenset(sensor_config.present)

    def reset(self) -> None:
        self.imu.reset()
        if self.gnss is not None:
            self.gnss.reset()

    def sample(self, due, sim, taken=None) -> dict:
        """{'state': VehicleState, and each due sensor's sample} ({} when none is due); a
        sample already ``taken`` at this instant ({name: sample}, e.g. what an autopilot link
        sent) is used as it is, not drawn again:
        'imu' ImuSample, 'odometry' OdomSample, 'depth' DepthSample, 'dvl' DvlSample,
        'altimeter' RangeSample, 'gnss' GnssSample, 'magnetometer' MagSample (a navigation
        sensor only when the vehicle has it; DVL and altimeter see ``sim.environment.seabed``).
        """
        if not (due - _NO_STATE):
            return {}
        taken = taken or {}
        st = taken.get("state") or sim.state
        out = {"state": st}
        for name in due & taken.keys():
            out[name] = taken[name]
        due = due - taken.keys()
        if "imu" in due:
            out["imu"] = self.imu.sample(st.quaternion, st.nu, st.nu_dot)
        if "odometry" in due:
            out["odometry"] = self.odometry.sample(st.position, st.quaternion, st.nu)
        if "depth" in due:
            out["depth"] = self.depth.sample(st.position, st.quaternion)
        if not due.isdisjoint(NAV_SENSORS):
            self._sample_navigation(due, st, sim.environment.seabed, out)
        return out

    def _sample_navigation(self, due, st, seabed, out: dict) -> None:
        if "dvl" in due and self.dvl is not None:
            out["dvl"] = self.dvl.sample(st.position, st.quaternion, st.nu, seabed)
        if "altimeter" in due and self.altimeter is not None:
            out["altimeter"] = self.altimeter.sample(st.position, st.quaternion, seabed)
        if "gnss" in due and self.gnss is not None:
            out["gnss"] = self.gnss.sample(st.position, st.quaternion,
                                           st.rotation @ st.nu[:3], st.nu[3:])
        if "magnetometer" in due and self.magnetometer is not None:
            out["magnetometer"] = self.magnetometer.sample(st.quaternion)
