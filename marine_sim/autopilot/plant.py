"""The physics an autopilot link drives: one vehicle and its sensor suite.

``SimPlant`` drives a :class:`~marine_sim.core.simulator.Simulator` of its own, or, given a
``runner=`` (:class:`~marine_sim.runtime.runner.Runner`: the node's, ``marine-sim hil``'s, a
world's vehicle), the runner's, through its one outside-clock entry point
(:meth:`~marine_sim.runtime.runner.Runner.external_step` / ``external_reset``), so that the
runner alone steps its simulator and counts its steps; it reads that runner's
:class:`~marine_sim.sensors.suite.SensorSuite`, so each sensor is modelled once, with one
noise stream:

* ``reset()``: back to t = 0 at the start pose (at rest; the runner's start pose, else level
  at ``start_position`` NED);
* ``step(dt, thruster_cmd, mode, fin_cmd=None)``: hold the commands for ``dt`` seconds and
  advance the physics by exactly ``dt`` (one ``Simulator.advance``); ``mode`` is ``"pwm"``
  [us] or ``"normalized"`` (ESC unit in [-1, 1], 0 = neutral);
* ``imu_sample()``: (specific force [m/s^2], angular rate [rad/s]) in the IMU axes (FRD),
  noise on, as lists of floats; ``kinematics()``: true position NED, velocity NED, quaternion body->NED, rates;
* ``pressure_pa()``, ``magnetic_field_gauss()``, ``gnss_sample()``, ``t``, ``state`` (the
  core VehicleState);
* ``hold()`` / ``release()``: a cradle: each step ends at rest at the held pose, and the
  sensors read a body at rest;
* ``taken``: {sensor: sample} drawn since the last step (a read-only view: the IMU's
  ImuSample is built when first read), for
  :meth:`marine_sim.runtime.runner.Runner.after_external_step` to publish the very samples
  the autopilot got.

The IMU is the suite's :class:`~marine_sim.sensors.imu.ImuModel`, re-discretised for the
autopilot's frame (``set_sample_period``) with a noise floor (``noise_floor``, per-sample std:
accel m/s^2, gyro rad/s) so it is never exactly constant (PX4 stalls on constant IMU data,
docs/sources.md); its inertial acceleration is the dynamics' own nu_dot at the sample
instant (the frame of :meth:`Simulator.advance_frame`, as :attr:`Simulator.state` has it),
not a finite difference.  The depth meter and, where the
vehicle file has them, the magnetometer and GNSS receiver are the suite's; a vehicle without a
magnetometer or GNSS section gets one from the settings' defaults for the autopilot only (the
topics have none, so there is still one model of each).
"""
from __future__ import annotations

import math
from collections.abc import Mapping as MappingABC
from dataclasses import dataclass, replace
from typing import Mapping

import numpy as np

from marine_sim.constants import DEFAULT_INTEGRATION_STEP, GRAVITY, WATER_DENSITY
from marine_sim.core.dynamics import (F_EULER, F_NU, F_NU_DOT, F_POSITION, F_QUATERNION,
                                      F_VELOCITY_NED, X_POSITION, X_QUATERNION, X_RATES,
                                      X_VELOCITY)
from marine_sim.core.environment import Environment
from marine_sim.core.kinematics import rotation_matrix
from marine_sim.core.simulator import Simulator
from marine_sim.sensors import GAUSS_PER_TESLA, GnssModel, MagnetometerModel
from marine_sim.sensors.suite import SensorSuite, nav_rngs
from marine_sim.vehicle.file import load_vehicle


@dataclass(frozen=True)
class PlantConfig:
    """Plant settings (SI). ``start_position`` NED [m]; ``water_temperature`` [deg C];
    ``noise_floor`` per-sample std of (accel [m/s^2], gyro [rad/s]) white noise below which
    the file's noise is raised; ``gnss_period`` [s] between GNSS fixes (None: the vehicle
    file's gnss rate); ``sensors`` {sensor: {key: value}} over the vehicle file's sensor
    settings (the ROS node passes its sensor parameters, so the autopilot reads what its
    topics show; None = the file's). The magnetic field is ``sensors.magnetometer``'s.
    ``environment``: the sea (waves, wind, current) the plant runs in, under ``water_density``
    and ``gravity``; None = calm water."""

    start_position: tuple = (0.0, 0.0, 0.5)
    integration_step: float = DEFAULT_INTEGRATION_STEP
    water_density: float = WATER_DENSITY
    gravity: float = GRAVITY
    water_temperature: float = 15.0
    noise_floor: tuple = (0.02, 0.002)
    gnss_period: float | None = None
    sensors: Mapping[str, Mapping[str, float]] | None = None
    environment: Environment | None = None


class SimPlant:
    """One vehicle in lockstep with an autopilot (module docstring)."""

    def __init__(self, vehicle, seed: int | None = 0, config: PlantConfig | None = None,
                 sample_period: float = 1.0 / 250.0, runner=None):
        self.config = cfg = config or PlantConfig()
        self.vehicle = load_vehicle(vehicle) if isinstance(vehicle, str) else vehicle
        self.runner = runner
        sensors = None
        if runner is None:
            env = replace(cfg.environment or Environment(), water_density=cfg.water_density,
                          gravity=cfg.gravity)
            self.sim = Simulator(self.vehicle, env, integration_step=cfg.integration_step,
                                 seed=seed)
            self._advance = self.sim.advance_frame
        else:             # the runner owns the simulator: read it, step it through the runner
            self.sim, sensors = runner.sim, runner.sensors
            self._advance = runner.external_step
        self.act = self.vehicle.actuators
        self.n_thrusters, self.n_fins = self.act.n_thrusters, self.act.n_fins
        self.fin_limits = np.array([f.max_deflection for f in self.act.fins], dtype=float)
        scfg = self.vehicle.sensor_config
        values = {k: {**v, **((cfg.sensors or {}).get(k) or {})}
                  for k, v in scfg.values.items()}
        gnss_rate = values["gnss"]["rate"]
        self.gnss_period = cfg.gnss_period or 1.0 / gnss_rate
        if sensors is None:   # no runner: a suite of our own (IMU at the frame, GNSS at its rate)
            rate = 1.0 / sample_period
            sensors = SensorSuite(scfg, values, {"imu": 1,
                                                 "gnss": max(1, round(self.gnss_period * rate))},
                                  rate, seed, cfg.water_density, cfg.gravity)
        self.sensors = sensors
        self.depth_meter = sensors.depth
        own = nav_rngs(None if seed is None else int(seed) + 1)   # only for models the suite lacks
        self.magnetometer = sensors.magnetometer or MagnetometerModel.from_values(
            values["magnetometer"], scfg.mount("magnetometer"), own["magnetometer"])
        self.gnss = sensors.gnss or GnssModel.from_values(
            values["gnss"], scfg.mount("gnss"), self.gnss_period, own["gnss"])
        self._pwm = np.array([_esc_pulse_map(t) for t in self.act.thrusters],
                             dtype=float).reshape(-1, 4)   # rows: pwm_min, neutral, max, db
        self._mode = None
        self.sample_period = 0.0
        self._taken: dict = {}
        self._pending: dict = {}   # "imu": True while the IMU's sample is not yet built
        self._held = None          # (position, quaternion) while held (hold)
        self.set_sample_period(sample_period)
        self.reset()

    # ------------------------------------------------------------------------- set-up
    def set_sample_period(self, dt: float) -> None:
        """(Re)discretise the IMU noise for a step of ``dt`` seconds (the autopilot frame)."""
        if dt == self.sample_period:
            return
        self.sensors.imu.set_sample_period(dt, self.config.noise_floor)
        self.sample_period = float(dt)

    def reset(self) -> None:
        """t = 0 at rest at the start pose (module docstring), thrusters stopped, neutral
        commands."""
        if self.runner is None:
            self.sim.reset(position=self.config.start_position)
            self.sensors.reset()
        else:
            self.runner.external_reset()
        if self.gnss is not self.sensors.gnss:
            self.gnss.reset()
        self._xv = None
        self._st = None
        self._taken = {}
        self._pending.clear()
        self._mode = None
        if self.n_thrusters:   # stopped: neutral pulses, or zero thrust without an ESC
            if np.all(np.isfinite(self._pwm)):
                self._set_thrusters(self._pwm[:, 1].copy(), "pwm")
            else:
                self._set_thrusters(np.zeros(self.n_thrusters), "thrust")
        if self.n_fins:
            self.sim.set_fin_commands(np.zeros(self.n_fins))
        self._frame = self.sim.frame()

    # ------------------------------------------------------------------------- running
    @property
    def t(self) -> float:
        """Simulation time [s] since the last reset."""
        return self.sim.time

    @property
    def state(self):
        """The core's :class:`~marine_sim.core.simulator.VehicleState` now (built once per
        step: nu_dot is the dynamics' own derivative)."""
        if self._st is None:
            self._st = self.sim.state
        return self._st

    def step(self, dt: float, thruster_cmd, mode: str = "pwm", fin_cmd=None) -> None:
        """Hold ``thruster_cmd`` (vehicle-file order; ``mode`` "pwm" [us] | "normalized"
        [-1, 1]) and ``fin_cmd`` [rad] for ``dt`` [s]; advance the physics by exactly dt."""
        if self.n_thrusters:
            self._set_thrusters(thruster_cmd, mode)
        if fin_cmd is not None and self.n_fins:
            self.sim.set_fin_commands(fin_cmd)
        self._frame = self._advance(dt)   # physics + what the sensors read, one call
        if self._held is not None:
            self._frame = self._held_frame()
        self._xv = None
        self._st = None
        self._taken = {}
        self._pending.clear()

    def hold(self, position=None, quaternion=None) -> None:
        """A cradle (a launch tether, a stand) from the next step on: every step still
        advances time and the actuators, then puts the body back at rest at ``position`` NED
        [m] and ``quaternion`` (w, x, y, z body->NED; None: the pose now), and the frame the
        sensors read has zero velocity and acceleration, as a held body's IMU reads it (the
        cradle's reaction balances weight, buoyancy and thrust; without that an IMU would
        read the free body's acceleration at a pose that never moves). :meth:`release` ends
        it."""
        x = self.sim.state_vector
        self._held = (np.array(x[0:3] if position is None else position, dtype=float),
                      np.array(x[3:7] if quaternion is None else quaternion, dtype=float))

    def release(self) -> None:
        """End :meth:`hold`: the next step is free again."""
        self._held = None

    @property
    def held(self) -> bool:
        return self._held is not None

    def _held_frame(self) -> list:
        self.sim.set_state(position=self._held[0], quaternion=self._held[1], nu=np.zeros(6))
        f = self.sim.frame()
        f[F_NU_DOT] = [0.0] * 6
        return f

    @property
    def taken(self) -> Mapping:
        """{sensor: sample} drawn since the last step (module docstring), read-only; the
        IMU's ImuSample is built when it is first read (:meth:`ImuModel.finish`): a frame
        nobody publishes never builds it, and the noise streams are the same either way."""
        return _StepSamples(self)

    def _built(self) -> dict:
        if self._pending.pop("imu", None):      # one C call: built once, from any thread
            self._taken["imu"] = self.sensors.imu.finish()
        return self._taken

    @property
    def _x(self) -> np.ndarray:
        """The kernel state now (a copy, taken once per step when a sensor needs it)."""
        if self._xv is None:
            self._xv = self.sim.state_vector
        return self._xv

    def _set_thrusters(self, cmd, mode: str) -> None:
        if mode != self._mode:
            self.sim.set_thruster_commands(cmd, mode)
            self._mode = mode
        else:
            self.sim.set_thruster_commands(cmd)

    @property
    def pwm_window(self) -> np.ndarray:
        """(m, 4): pwm_min, neutral, pwm_max, deadband [us] of each thruster's ESC."""
        return self._pwm.copy()

    # ------------------------------------------------------------------------- sensors
    def kinematics(self):
        """True (position NED [m], velocity NED [m/s], quaternion w,x,y,z body->NED,
        body rates p,q,r [rad/s]) as Python float lists (no array churn for the wire)."""
        f = self._frame
        return f[F_POSITION], f[F_VELOCITY_NED], f[F_QUATERNION], f[F_NU][3:]

    @property
    def frame(self) -> list:
        """The state now as :meth:`Simulator.frame` lays it out (Python floats; slices
        :data:`marine_sim.core.dynamics.F_POSITION` ... ``F_NU_DOT``)."""
        return self._frame

    def body_velocity(self) -> list:
        """True body velocity (u, v, w) FRD [m/s] as Python floats."""
        return self._frame[F_NU][:3]

    def euler(self) -> tuple:
        """ZYX (roll, pitch, yaw) [rad] of the body."""
        return tuple(self._frame[F_EULER])

    def imu_true(self):
        """Noise-free (specific force [m/s^2], angular rate [rad/s]) at the IMU, IMU axes."""
        st = self.state
        f, w, _q = self.sensors.imu.true_outputs(st.quaternion, st.nu, st.nu_dot)
        return f, w

    def imu_sample(self):
        """(specific force [m/s^2], angular rate [rad/s]) of the suite's IMU with its noise,
        as lists of floats (one sample per step, noise discretised for ``sample_period``),
        from this step's frame (no VehicleState)."""
        f = self._frame
        imu = self.sensors.imu
        if imu.mount_is_square:    # the ImuSample: built when ``taken`` is read
            force, rate = imu.sample_triads(f[F_QUATERNION], f[F_NU], f[F_NU_DOT])
            self._pending["imu"] = True
        else:
            self._taken["imu"], force, rate = imu.sample_values(f[F_QUATERNION], f[F_NU],
                                                                f[F_NU_DOT])
        return force, rate   # the runner takes the state at this instant from the sim

    def pressure_pa(self) -> float:
        """Absolute pressure at the depth port [Pa]: atmosphere + rho g depth, with noise."""
        x = self._x
        sample = self.depth_meter.sample(x[X_POSITION], x[X_QUATERNION])
        self._taken["depth"] = sample
        return sample.pressure

    def magnetic_field_gauss(self) -> np.ndarray:
        """The magnetometer's reading (sensor frame, FRD when mounted square) [gauss], with
        its noise and hard iron."""
        sample = self.magnetometer.sample(self._x[X_QUATERNION])
        if self.magnetometer is self.sensors.magnetometer:
            self._taken["magnetometer"] = sample
        return sample.field * GAUSS_PER_TESLA

    def gnss_sample(self):
        """One :class:`~marine_sim.sensors.GnssSample` of the antenna (no fix while it is
        under water); call it once per ``gnss_period``."""
        x = self._x
        rot = rotation_matrix(x[X_QUATERNION])
        sample = self.gnss.sample(x[X_POSITION], x[X_QUATERNION], rot @ x[X_VELOCITY],
                                  x[X_RATES])
        if self.gnss is self.sensors.gnss:
            self._taken["gnss"] = sample
        return sample


def _esc_pulse_map(thruster) -> tuple:
    """(pwm_min, neutral, pwm_max, deadband) [us] of a thruster's ESC (NaN without one)."""
    if "pwm" not in thruster.modes:
        return (math.nan,) * 4
    esc = thruster.esc
    return float(esc.pwm_min), float(esc.neutral), float(esc.pwm_max), float(esc.deadband)


class _StepSamples(MappingABC):
    """:attr:`SimPlant.taken`: the plant's samples of this step, the IMU's built on first
    read (``len``, ``in`` and ``keys`` do not build it)."""

    def __init__(self, plant: SimPlant):
        self._plant = plant

    def __getitem__(self, name):
        plant = self._plant
        return (plant._built() if name == "imu" else plant._taken)[name]

    def __iter__(self):
        return iter(self._names())

    def __len__(self) -> int:
        return len(self._names())

    def __contains__(self, name) -> bool:
        return name in self._names()

    def _names(self) -> list:
        plant = self._plant
        names = list(plant._taken)
        if "imu" in plant._pending and "imu" not in names:
            names.append("imu")
        return names
