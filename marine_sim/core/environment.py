"""The water the vehicle moves in: density, gravity, current, waves, wind, a constant disturbance.

The current is irrotational, given in NED; the hydrodynamic terms see nu_r = nu - nu_c with
nu_c = (R^T v_c, 0, 0, 0) (Fossen, "Handbook of Marine Craft Hydrodynamics and Motion Control",
2011, §8.3). It is constant by default; optionally each NED component follows a first-order
Gauss-Markov process (:class:`GaussMarkovCurrent`), or its horizontal speed and direction do,
bounded (:class:`CurrentVariation`), and it may scale with depth (``current_profile``). The
disturbance is a constant "bias" force and moment fixed in NED. Waves
(:mod:`marine_sim.core.waves`) and wind (:mod:`marine_sim.core.wind`) vary in time; the
simulator evaluates them at the vehicle (:mod:`marine_sim.core.sea`). The seabed
(:mod:`marine_sim.core.seabed`) is a plane below the origin; by default there is none (deep
water, which also sets the waves' dispersion).

The defaults of the constants are :mod:`marine_sim.constants`' (one source for the whole
package); :func:`parse_environment` reads an ``environment:`` mapping of a vehicle or world
file.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from marine_sim.constants import AIR_DENSITY, GRAVITY, WATER_DENSITY  # noqa: F401 (re-exported)
from marine_sim.core.seabed import Seabed
from marine_sim.core.waves import SeaState
from marine_sim.core.wind import Wind

WAVE_UPDATE_PERIOD = 0.01   # s, the longest interval waves and wind are held constant over


@dataclass(frozen=True)
class GaussMarkovCurrent:
    """First-order Gauss-Markov variation of each NED current component about its mean.

    v_dot = -(v - v_mean) / time_constant + w, stationary standard deviation ``sigma`` [m/s].
    Discretised exactly over each simulator step, so statistics do not depend on the step.
    """

    time_constant: float = 300.0
    sigma: float = 0.05

    def __post_init__(self):
        if not (self.time_constant > 0 and math.isfinite(self.time_constant)):
            raise ValueError(f"current time_constant must be > 0 s, got {self.time_constant}")
        if not (self.sigma >= 0 and math.isfinite(self.sigma)):
            raise ValueError(f"current sigma must be >= 0 m/s, got {self.sigma}")


@dataclass(frozen=True)
class CurrentVariation:
    """Slow variation of the horizontal current's speed and direction about the mean of
    ``current_ned``: each a first-order Gauss-Markov process with ``time_constant`` [s] and
    stationary standard deviations ``speed_sigma`` [m/s], ``direction_sigma`` [rad]
    (discretised exactly over each step), the speed kept within ``speed_limits`` [m/s]
    (reflected at the bounds)."""

    time_constant: float = 600.0
    speed_sigma: float = 0.05
    direction_sigma: float = 0.1
    speed_limits: tuple = (0.0, 3.0)

    def __post_init__(self):
        if not (self.time_constant > 0 and math.isfinite(self.time_constant)):
            raise ValueError(f"current variation time_constant must be > 0 s, got "
                             f"{self.time_constant}")
        for name in ("speed_sigma", "direction_sigma"):
            v = getattr(self, name)
            if not (v >= 0 and math.isfinite(v)):
                raise ValueError(f"current variation {name} must be >= 0, got {v}")
        lo, hi = (float(v) for v in self.speed_limits)
        if not (0 <= lo < hi and math.isfinite(hi)):
            raise ValueError(f"current variation speed_limits must be 0 <= min < max, got "
                             f"{self.speed_limits}")


@dataclass(frozen=True)
class SeaOverride:
    """The sea a run gives (the node's ``sea:=parameters``) in place of the vehicle file's:
    ``waves`` (:class:`~marine_sim.core.waves.SeaState`), ``wind``
    (:class:`~marine_sim.core.wind.Wind`), ``current_variation`` (:class:`CurrentVariation`),
    each None for none."""

    waves: SeaState | None = None
    wind: Wind | None = None
    current_variation: CurrentVariation | None = None


@dataclass(frozen=True)
class Environment:
    """Water density [kg/m^3], gravity [m/s^2], current in NED [m/s] and a constant NED
    disturbance (force N,E,D [N]; moment about N,E,D [N m]) applied at the body origin;
    ``seabed``: the plane seabed (default ``Seabed()``: depth math.inf, none).

    current_profile: ((depth [m], factor [-]), ...) ascending depths: the current at depth d
    is the surface current times the factor interpolated at d (constant beyond the ends);
    None: the same at every depth. waves: a :class:`~marine_sim.core.waves.SeaState`;
    wind: a :class:`~marine_sim.core.wind.Wind` (loads on craft whose file gives
    ``wind_loads``); air_density [kg/m^3]; wave_update_period [s]: waves, wind and the varying
    current are evaluated at the vehicle at least this often (held constant in between)."""

    water_density: float = WATER_DENSITY
    gravity: float = GRAVITY
    current_ned: tuple = (0.0, 0.0, 0.0)
    disturbance_ned: tuple = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    current_gauss_markov: GaussMarkovCurrent | None = None
    seabed: Seabed = Seabed()
    current_variation: CurrentVariation | None = None
    current_profile: tuple | None = None
    waves: SeaState | None = None
    wind: Wind | None = None
    air_density: float = AIR_DENSITY
    wave_update_period: float = WAVE_UPDATE_PERIOD
    current: np.ndarray = field(init=False, repr=False)
    disturbance: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        for name, value in (("water_density", self.water_density), ("gravity", self.gravity),
                            ("air_density", self.air_density),
                            ("wave_update_period", self.wave_update_period)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"environment {name} must be a finite number > 0, got {value}")
        if not isinstance(self.seabed, Seabed):
            raise ValueError(f"environment seabed must be a marine_sim.core.seabed.Seabed, got "
                             f"{self.seabed!r}")
        current = np.asarray(self.current_ned, dtype=float)
        disturbance = np.asarray(self.disturbance_ned, dtype=float)
        if current.shape != (3,) or not np.all(np.isfinite(current)):
            raise ValueError(f"current_ned must be 3 finite numbers (N, E, D) [m/s], got "
                             f"{self.current_ned!r}")
        if disturbance.shape != (6,) or not np.all(np.isfinite(disturbance)):
            raise ValueError("disturbance_ned must be 6 finite numbers (F_N, F_E, F_D [N], "
                             f"M_N, M_E, M_D [N m]), got {self.disturbance_ned!r}")
        object.__setattr__(self, "current", current)
        object.__setattr__(self, "disturbance", disturbance)
        if self.current_profile is not None:
            prof = np.asarray(self.current_profile, dtype=float)
            if (prof.ndim != 2 or prof.shape[1] != 2 or prof.shape[0] < 1
                    or not np.all(np.isfinite(prof)) or np.any(np.diff(prof[:, 0]) <= 0)
                    or np.any(prof[:, 0] < 0)):
                raise ValueError("current_profile must be (depth [m], factor) pairs at "
                                 f"ascending depths >= 0, got {self.current_profile!r}")
            object.__setattr__(self, "current_profile", tuple(map(tuple, prof.tolist())))
        if self.current_variation is not None and self.current_gauss_markov is not None:
            raise ValueError("give either current_gauss_markov (per NED component) or "
                             "current_variation (speed and direction), not both")

    @property
    def time_varying(self) -> bool:
        """True when waves, wind, a current profile or a varying current need evaluating at
        the vehicle during a run (:mod:`marine_sim.core.sea`)."""
        return (self.waves is not None or self.wind is not None
                or self.current_profile is not None or self.current_variation is not None)

    def profile_factor(self, depth: float) -> float:
        """The current profile's factor at ``depth`` [m] (1 without a profile)."""
        if self.current_profile is None:
            return 1.0
        prof = np.asarray(self.current_profile)
        return float(np.interp(depth, prof[:, 0], prof[:, 1]))


def gauss_markov_update(value: np.ndarray, mean: np.ndarray, model: GaussMarkovCurrent,
                        dt: float, rng: np.random.Generator) -> np.ndarray:
    """Exact discrete step of the Gauss-Markov process over dt seconds."""
    a = math.exp(-dt / model.time_constant)
    noise = model.sigma * math.sqrt(1.0 - a * a) * rng.standard_normal(value.shape)
    return mean + a * (value - mean) + noise


def current_variation_update(speed: float, direction: float, mean_speed: float,
                             mean_direction: float, model: CurrentVariation, dt: float,
                             rng: np.random.Generator) -> tuple[float, float]:
    """Exact discrete Gauss-Markov step of (speed [m/s], direction [rad]) over dt seconds,
    the speed reflected into ``model.speed_limits``."""
    a = math.exp(-dt / model.time_constant)
    b = math.sqrt(1.0 - a * a)
    z = rng.standard_normal(2)
    speed = mean_speed + a * (speed - mean_speed) + model.speed_sigma * b * z[0]
    direction = mean_direction + a * (direction - mean_direction) + model.direction_sigma * b * z[1]
    lo, hi = model.speed_limits
    for _ in range(4):        # reflect (a step is never several ranges wide in practice)
        if speed < lo:
            speed = 2 * lo - speed
        elif speed > hi:
            speed = 2 * hi - speed
    return min(max(speed, lo), hi), direction


ENVIRONMENT_KEYS = ("water_density", "gravity", "air_density", "current", "current_profile",
                    "current_variation", "current_gauss_markov", "disturbance", "waves", "wind",
                    "wave_update_period")


def parse_environment(raw, source: str, key: str = "environment",
                      base: Environment | None = None) -> Environment:
    """An ``environment:`` mapping (of a vehicle or world file) -> :class:`Environment`, on top
    of ``base`` (default: the defaults). Keys (SI, angles in rad, NED):

        water_density, gravity, air_density, wave_update_period: numbers
        current: [N, E, D] m/s;  disturbance: [F_N, F_E, F_D, M_N, M_E, M_D]
        current_profile: [[depth, factor], ...]
        current_variation: {time_constant, speed_sigma, direction_sigma, speed_limits: [lo, hi]}
        current_gauss_markov: {time_constant, sigma}
        waves: {spectrum: jonswap | pierson_moskowitz | regular, hs, tp, gamma, direction,
                spreading, components, directions, seed}
        wind: {speed, direction (from), gusts: harris | none, components, seed}

    Problems raise the ConfigFileError kind of the file being read (:func:`marine_sim.schema.
    reading`), naming ``source`` and the dotted key."""
    from dataclasses import replace

    from marine_sim import schema

    env = base or Environment()
    sect = schema.check_keys(raw if raw is not None else {}, key, source,
                             optional=ENVIRONMENT_KEYS)
    kw = {}
    for name in ("water_density", "gravity", "air_density", "wave_update_period"):
        if name in sect:
            kw[name] = schema.number(sect[name], f"{key}.{name}", source, strictly_positive=True)
    if "current" in sect:
        kw["current_ned"] = tuple(schema.vector(sect["current"], 3, f"{key}.current", source))
    if "disturbance" in sect:
        kw["disturbance_ned"] = tuple(schema.vector(sect["disturbance"], 6,
                                                    f"{key}.disturbance", source))
    if "current_profile" in sect:
        prof = sect["current_profile"]
        kw["current_profile"] = None if prof is None else tuple(
            tuple(schema.vector(row, 2, f"{key}.current_profile[{i}]", source))
            for i, row in enumerate(prof if isinstance(prof, list) else [prof]))

    def sub(name, cls, fields, convert=None):
        if name not in sect:
            return
        if sect[name] is None:
            kw[name] = None
            return
        s = schema.check_keys(sect[name], f"{key}.{name}", source, optional=fields)
        args = {}
        for f in fields:
            if f in s:
                args[f] = (convert or {}).get(f, lambda v, k: schema.number(v, k, source))(
                    s[f], f"{key}.{name}.{f}")
        try:
            kw[name] = cls(**args)
        except (TypeError, ValueError) as exc:
            raise schema.file_error(source, f"{key}.{name}", str(exc)) from None

    def integer(v, k):
        if isinstance(v, bool) or not isinstance(v, int):
            raise schema.file_error(source, k, f"must be an integer, got {v!r}")
        return v

    def optional_number(v, k):
        return None if v is None else schema.number(v, k, source)

    def choice(options):
        def read(v, k):
            return None if v in (None, "none") else schema.string(v, k, source, choices=options)
        return read

    sub("current_gauss_markov", GaussMarkovCurrent, ("time_constant", "sigma"))
    sub("current_variation", CurrentVariation,
        ("time_constant", "speed_sigma", "direction_sigma", "speed_limits"),
        {"speed_limits": lambda v, k: tuple(schema.vector(v, 2, k, source))})
    sub("waves", SeaState, ("spectrum", "hs", "tp", "gamma", "direction", "spreading",
                            "components", "directions", "seed"),
        {"spectrum": lambda v, k: schema.string(v, k, source, choices=("jonswap",
                                                "pierson_moskowitz", "regular")),
         "spreading": optional_number, "components": integer, "directions": integer,
         "seed": integer})
    sub("wind", Wind, ("speed", "direction", "gusts", "components", "seed"),
        {"gusts": choice(("harris",)), "components": integer, "seed": integer})
    try:
        return replace(env, **kw)
    except ValueError as exc:
        raise schema.file_error(source, key, str(exc)) from None
