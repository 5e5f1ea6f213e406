"""Seeded sensor-noise processes: white noise + bias random walk (optionally Gauss-Markov),
turn-on bias, quantisation and saturation.  ROS-free numpy.

Discretisation for a sample period dt (the standard continuous-to-discrete mapping used by
gz-sensors' ImuSensor, Kalibr's IMU noise model wiki page and uuv_simulator's IMU plugin):

* white noise, continuous density sigma_c [unit/sqrt(Hz)]: per-sample sigma_d = sigma_c / sqrt(dt);
* bias random walk, density sigma_b [unit*sqrt(Hz)] (i.e. unit/s/sqrt(Hz)):
  b_k+1 = b_k + sigma_b * sqrt(dt) * N(0, 1);  with a correlation time tau > 0 the bias is a
  first-order Gauss-Markov process instead: b_k+1 = phi * b_k + sigma_b * sqrt(tau/2 (1 - phi^2))
  * N(0, 1), phi = exp(-dt/tau) (stationary std sigma_b sqrt(tau/2));
* turn-on bias: drawn once, N(0, sigma_on) per axis.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def make_rngs(seed: int | None, n: int) -> list[np.random.Generator]:
    """``n`` independent generators from one seed (None or negative = OS entropy)."""
    ss = np.random.SeedSequence(None if seed is None or seed < 0 else int(seed))
    return [np.random.Generator(np.random.PCG64(s)) for s in ss.spawn(n)]


def quantise(x, resolution: float):
    """Round to the nearest multiple of ``resolution`` (no-op when resolution <= 0)."""
    if resolution <= 0.0:
        return x
    return np.round(np.asarray(x, dtype=float) / resolution) * resolution


def saturate(x, limit: float):
    """Clamp to [-limit, limit] (no-op when limit <= 0)."""
    if limit <= 0.0:
        return x
    return np.clip(x, -limit, limit)


@dataclass(frozen=True)
class NoiseSpec:
    """Noise of one vector quantity (same on every axis).

    noise_density [u/sqrt(Hz)], bias_random_walk [u sqrt(Hz)] (u/s/sqrt(Hz)),
    bias_correlation_time [s] (0 = pure random walk), turn_on_bias_sigma [u],
    resolution [u] (quantisation step, 0 = off), range [u] (saturation, 0 = off).
    """

    noise_density: float = 0.0
    bias_random_walk: float = 0.0
    bias_correlation_time: float = 0.0
    turn_on_bias_sigma: float = 0.0
    resolution: float = 0.0
    range: float = 0.0

    def white_sigma(self, dt: float) -> float:
        """Per-sample standard deviation of the white noise at sample period dt [u]."""
        return self.noise_density / math.sqrt(dt) if self.noise_density > 0 else 0.0

    def sample_variance(self, dt: float) -> float:
        """Variance reported in covariances: white per-sample variance + turn-on bias variance
        + quantisation (res^2/12) [u^2]."""
        return (self.white_sigma(dt) ** 2 + self.turn_on_bias_sigma ** 2
                + self.resolution ** 2 / 12.0)


class NoiseProcess:
    """White noise + bias of an ``n``-vector, sampled every ``dt`` seconds."""

    def __init__(self, spec: NoiseSpec, dt: float, n: int, rng: np.random.Generator):
        if not dt > 0:
            raise ValueError(f"sample period must be > 0 s, got {dt!r}")
        self.spec, self.dt, self.n, self.rng = spec, float(dt), int(n), rng
        self._sigma_w = spec.white_sigma(dt)
        tau = spec.bias_correlation_time
        if tau > 0:
            self._phi = math.exp(-dt / tau)
            self._sigma_b = spec.bias_random_walk * math.sqrt(tau / 2.0 * (1.0 - self._phi ** 2))
        else:
            self._phi = 1.0
            self._sigma_b = spec.bias_random_walk * math.sqrt(dt)
        # a triad with white noise and a drifting bias, no quantisation or saturation (every
        # IMU axis set): apply_list's operations written out per axis
        self._triad = (self.n == 3 and self._sigma_w > 0 and self._sigma_b > 0
                       and spec.resolution <= 0.0 and spec.range <= 0.0)
        self.reset()

    def reset(self) -> None:
        """Draw a new turn-on bias; zero the drifting bias."""
        self.turn_on = (self.rng.normal(0.0, self.spec.turn_on_bias_sigma, self.n)
                        if self.spec.turn_on_bias_sigma > 0 else np.zeros(self.n))
        self.drift = np.zeros(self.n)

    @property
    def turn_on(self) -> np.ndarray:
        return np.array(self._turn_on)

    @turn_on.setter
    def turn_on(self, value) -> None:
        self._turn_on = np.asarray(value, dtype=float).reshape(self.n).tolist()

    @property
    def drift(self) -> np.ndarray:
        return np.array(self._drift)

    @drift.setter
    def drift(self, value) -> None:
        self._drift = np.asarray(value, dtype=float).reshape(self.n).tolist()

    @property
    def bias(self) -> np.ndarray:
        return self.turn_on + self.drift

    def apply(self, true_value) -> np.ndarray:
        """One sample: saturate(quantise(true + bias + white)); then advance the bias by dt."""
        return np.array(self.apply_list(np.asarray(true_value, dtype=float).tolist()))

    def apply_list(self, true_value: list) -> list:
        """:meth:`apply` on a list of Python floats (the per-frame path: an autopilot link
        samples the IMU every frame, where numpy's per-call cost on 3 values dominated); the
        same float operations in the same order and the same draws."""
        if self._triad:
            return self._apply_triad(true_value)
        x = [(t + on) + d for t, on, d in zip(true_value, self._turn_on, self._drift)]
        n, sw, sb = self.n, self._sigma_w, self._sigma_b
        # one call for both draws: rng.normal(0, s, n) is 0.0 + s * standard_normal, element
        # by element from the same stream, so white-then-bias in one standard_normal(2n)
        # gives the very same numbers
        z = self.rng.standard_normal((sw > 0) * n + (sb > 0) * n).tolist() if sw > 0 or sb > 0 \
            else ()
        if sw > 0:
            x = [v + (0.0 + sw * w) for v, w in zip(x, z[:n])]
            z = z[n:]
        if sb > 0:
            phi = self._phi
            self._drift = [phi * d + (0.0 + sb * b) for d, b in zip(self._drift, z)]
        if self.spec.resolution > 0.0 or self.spec.range > 0.0:
            return saturate(quantise(np.array(x), self.spec.resolution),
                            self.spec.range).tolist()
        return x

    def _apply_triad(self, true_value) -> list:
        """:meth:`apply_list` for a triad with white noise and bias drift only (``_triad``):
        the general path's operations axis by axis, in its order, on its one draw of six."""
        t0, t1, t2 = true_value
        o0, o1, o2 = self._turn_on
        d0, d1, d2 = self._drift
        w0, w1, w2, b0, b1, b2 = self.rng.standard_normal(6).tolist()
        sw, sb, phi = self._sigma_w, self._sigma_b, self._phi
        self._drift = [phi * d0 + (0.0 + sb * b0), phi * d1 + (0.0 + sb * b1),
                       phi * d2 + (0.0 + sb * b2)]
        return [((t0 + o0) + d0) + (0.0 + sw * w0), ((t1 + o1) + d1) + (0.0 + sw * w1),
                ((t2 + o2) + d2) + (0.0 + sw * w2)]
