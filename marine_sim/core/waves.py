"""Linear (Airy) irregular waves: spectra, a seeded sum of components, kinematics, excitation.

Spectra (DNV-RP-C205 "Environmental conditions and environmental loads", §3.5.5):

* Pierson-Moskowitz (the two-parameter form, Bretschneider / ITTC):
  S_PM(w) = 5/16 Hs^2 w_p^4 w^-5 exp(-5/4 (w/w_p)^-4)                         [m^2 s/rad]
* JONSWAP: S_J(w) = A_g S_PM(w) gamma^exp(-(w - w_p)^2 / (2 sigma^2 w_p^2)),
  A_g = 1 - 0.287 ln(gamma), sigma = 0.07 (w <= w_p), 0.09 (w > w_p).

Directional spreading (DNV-RP-C205 §3.5.8): D(theta) = Gamma(1 + n/2) / (sqrt(pi) Gamma(1/2 + n/2))
cos^n(theta - theta_0) for |theta - theta_0| < pi/2; none (long-crested) by default.

The sea is realised as a sum of components i with amplitude a_i = sqrt(2 S(w_i) D(theta_j)
dw dtheta), frequencies spread over [0.4, 4] w_p (one per bin, placed at a seeded random point of
its bin so that the record does not repeat after 2 pi / dw) and seeded random phases: the same
seed gives the same sea. Directions are the directions the waves travel *towards*, clockwise from
north (NED). Dispersion w^2 = g k tanh(k h) (deep water: k = w^2 / g), h the water depth.

Kinematics at a point NED (n, e, d) (d >= 0 below the mean surface; a point above it takes the
mean-surface values), with phase psi_i = k_i (n cos theta_i + e sin theta_i) - w_i t + phi_i:
  eta = sum a cos psi, horizontal velocity along theta_i a w F_h cos psi, upward velocity
  a w F_v sin psi, F_h = cosh(k (h - d)) / sinh(k h), F_v = sinh(k (h - d)) / sinh(k h)
  (deep water: both exp(-k d)); the local accelerations their time derivatives. Chakrabarti,
  "Hydrodynamics of Offshore Structures" (1987) ch. 3; DNV-RP-C205 §3.2.2.
  The force of the water's pressure gradient on a body (Froude-Krylov, and the added mass's
  share) follows the material acceleration Du/Dt = du/dt + (u . grad) u (Euler's equation;
  Auton, Hunt & Prud'homme, "The force exerted on a body in inviscid unsteady non-uniform
  rotational flow", J. Fluid Mech. 197, 1988), so the convective part (u . grad) u =
  grad(|u|^2 / 2) of the linear field is computed too (:func:`convective_acceleration`). It is
  second order in the wave steepness, but its mean is what keeps a body that rides the orbits
  at its mean depth: the local acceleration sampled along the orbit has the mean
  -sum k a^2 w^2 exp(-2 k d) (downward in deep water), which (u . grad) u cancels.

Surface craft: the first-order excitation is either a force RAO per heading and frequency from
the vehicle file (:class:`ForceRao`) or, by default, the Froude-Krylov force of the incident
wave on a wall-sided box of the craft's length, beam and draft with Smith's depth correction
exp(-k T) (:func:`box_excitation`): the hydrostatic pressure of the undisturbed wave integrated
over the waterplane. Diffraction is approximated by the added mass and damping acting on the
fluid's motion relative to the hull (the orbital velocity and acceleration at half draft); the
radiation forces are the hull's constant added mass and damping. See docs/environment.md.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from marine_sim.constants import GRAVITY
from marine_sim.jit import jit

SPECTRA = ("jonswap", "pierson_moskowitz", "regular")
BAND = (0.4, 4.0)          # realised frequency band, multiples of the peak frequency w_p


@dataclass(frozen=True)
class SeaState:
    """A sea state: ``spectrum`` (jonswap | pierson_moskowitz | regular), significant wave
    height ``hs`` [m] (regular: the wave height H = 2 a), peak period ``tp`` [s] (regular: the
    period), JONSWAP peak enhancement ``gamma`` [-], main ``direction`` the waves travel towards
    [rad, clockwise from north], cos^n ``spreading`` exponent n (None: long-crested),
    ``components`` frequencies x ``directions`` directions, ``seed`` of the phases and
    frequencies."""

    hs: float
    tp: float
    spectrum: str = "jonswap"
    gamma: float = 3.3
    direction: float = 0.0
    spreading: float | None = None
    components: int = 100
    directions: int = 1
    seed: int = 0

    def __post_init__(self):
        if self.spectrum not in SPECTRA:
            raise ValueError(f"waves spectrum must be one of {', '.join(SPECTRA)}, got "
                             f"{self.spectrum!r}")
        for name, value in (("hs", self.hs), ("tp", self.tp)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"waves {name} must be a finite number > 0, got {value}")
        if not (math.isfinite(self.gamma) and self.gamma >= 1.0):
            raise ValueError(f"waves gamma must be >= 1, got {self.gamma}")
        if not math.isfinite(self.direction):
            raise ValueError(f"waves direction must be finite [rad], got {self.direction}")
        if self.spreading is not None and not (math.isfinite(self.spreading)
                                               and self.spreading > 0):
            raise ValueError(f"waves spreading exponent must be > 0 (or none), got "
                             f"{self.spreading}")
        if int(self.components) != self.components or self.components < 1:
            raise ValueError(f"waves components must be an integer >= 1, got {self.components}")
        if int(self.directions) != self.directions or self.directions < 1:
            raise ValueError(f"waves directions must be an integer >= 1, got {self.directions}")
        if self.spreading is None and self.directions != 1:
            raise ValueError("waves directions > 1 need a spreading exponent")

    @property
    def peak_frequency(self) -> float:
        """w_p = 2 pi / Tp [rad/s]."""
        return 2.0 * math.pi / self.tp


def pierson_moskowitz(omega, hs: float, tp: float) -> np.ndarray:
    """S_PM(w) [m^2 s/rad] at w [rad/s] (module docstring)."""
    w = np.asarray(omega, dtype=float)
    wp = 2.0 * math.pi / tp
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        s = 5.0 / 16.0 * hs * hs * wp ** 4 * w ** -5.0 * np.exp(-1.25 * (w / wp) ** -4.0)
    return np.where(w > 0.0, s, 0.0)


def jonswap(omega, hs: float, tp: float, gamma: float = 3.3) -> np.ndarray:
    """S_J(w) [m^2 s/rad] at w [rad/s] (module docstring; gamma = 1 is S_PM)."""
    w = np.asarray(omega, dtype=float)
    wp = 2.0 * math.pi / tp
    sigma = np.where(w <= wp, 0.07, 0.09)
    peak = gamma ** np.exp(-0.5 * ((w - wp) / (sigma * wp)) ** 2)
    return (1.0 - 0.287 * math.log(gamma)) * pierson_moskowitz(w, hs, tp) * peak


def spectrum(sea: SeaState, omega) -> np.ndarray:
    """The sea state's frequency spectrum S(w) [m^2 s/rad] (a regular sea has none)."""
    if sea.spectrum == "pierson_moskowitz":
        return pierson_moskowitz(omega, sea.hs, sea.tp)
    if sea.spectrum == "jonswap":
        return jonswap(omega, sea.hs, sea.tp, sea.gamma)
    raise ValueError("a regular wave has no spectrum")


def spreading_function(theta, n: float) -> np.ndarray:
    """D(theta) [1/rad], cos^n about 0, zero beyond +-pi/2, integral 1 (module docstring)."""
    th = np.asarray(theta, dtype=float)
    norm = math.gamma(1.0 + n / 2.0) / (math.sqrt(math.pi) * math.gamma(0.5 + n / 2.0))
    return np.where(np.abs(th) < 0.5 * math.pi, norm * np.abs(np.cos(th)) ** n, 0.0)


def wave_number(omega, depth: float, gravity: float) -> np.ndarray:
    """k [rad/m] with w^2 = g k tanh(k h) (Newton from the deep-water k = w^2/g; depth inf or
    > half the deep-water wavelength of every component: deep water)."""
    w = np.asarray(omega, dtype=float)
    k = w * w / gravity
    if not math.isfinite(depth):
        return k
    k = np.maximum(k, w / math.sqrt(gravity * depth))   # start above the root: monotone
    for _ in range(50):
        th = np.tanh(k * depth)
        f = gravity * k * th - w * w
        df = gravity * th + gravity * k * depth * (1.0 - th * th)
        step = f / df
        k = k - step
        if np.all(np.abs(step) <= 1e-14 * k):
            break
    return k


@dataclass(frozen=True)
class WaveComponents:
    """A realised sea: per component amplitude a [m], frequency w [rad/s], wave number k
    [rad/m], direction theta [rad, towards, clockwise from north], phase phi [rad]; ``depth``
    [m] (inf: deep water)."""

    amplitude: np.ndarray
    omega: np.ndarray
    k: np.ndarray
    direction: np.ndarray
    phase: np.ndarray
    depth: float

    @property
    def variance(self) -> float:
        """m0 of the realisation, sum a^2 / 2 [m^2]."""
        return float(0.5 * np.sum(self.amplitude ** 2))


def realise(sea: SeaState, depth: float = math.inf, gravity: float = GRAVITY) -> WaveComponents:
    """The seeded components of ``sea`` in water ``depth`` [m] (module docstring)."""
    rng = np.random.default_rng(sea.seed)
    wp = sea.peak_frequency
    if sea.spectrum == "regular":
        omega = np.array([wp])
        amp = np.array([0.5 * sea.hs])
        theta = np.array([sea.direction])
        phase = np.array([0.0])
    else:
        nf = int(sea.components)
        edges = np.linspace(BAND[0] * wp, BAND[1] * wp, nf + 1)
        dw = edges[1] - edges[0]
        omega = edges[:-1] + dw * rng.uniform(0.0, 1.0, nf)
        s = spectrum(sea, omega)
        if sea.spreading is None:
            theta = np.full(nf, sea.direction)
            amp = np.sqrt(2.0 * s * dw)
        else:
            nd = int(sea.directions)
            dth = math.pi / nd
            rel = -0.5 * math.pi + dth * (np.arange(nd) + 0.5)
            weight = spreading_function(rel, sea.spreading) * dth
            weight = weight / weight.sum()          # the discrete sum keeps the variance
            omega = np.repeat(omega, nd)
            amp = np.sqrt(2.0 * np.repeat(s, nd) * dw * np.tile(weight, nf))
            theta = sea.direction + np.tile(rel, nf)
        phase = rng.uniform(0.0, 2.0 * math.pi, omega.size)
    k = wave_number(omega, depth, gravity)
    for arr in (amp, omega, k, theta, phase):
        arr.setflags(write=False)
    return WaveComponents(amp, omega, k, theta, phase, float(depth))


def _profiles(c: WaveComponents, d: float) -> tuple[np.ndarray, np.ndarray]:
    """(F_h, F_v) at depth d >= 0 below the mean surface (module docstring)."""
    if not math.isfinite(c.depth) or np.all(c.k * c.depth > 20.0):
        e = np.exp(-c.k * d)
        return e, e
    h = c.depth
    dd = min(d, h)
    s = np.sinh(c.k * h)
    return np.cosh(c.k * (h - dd)) / s, np.sinh(c.k * (h - dd)) / s


def phases(c: WaveComponents, north: float, east: float, t: float) -> np.ndarray:
    """psi_i = k_i (n cos theta_i + e sin theta_i) - w_i t + phi_i [rad]."""
    return (c.k * (north * np.cos(c.direction) + east * np.sin(c.direction))
            - c.omega * t + c.phase)


def elevation(c: WaveComponents, north: float, east: float, t: float) -> float:
    """Surface elevation eta [m, positive up] at (north, east) [m] and time t [s]."""
    return float(np.sum(c.amplitude * np.cos(phases(c, north, east, t))))


def kinematics(c: WaveComponents, position, t: float) -> tuple[np.ndarray, np.ndarray]:
    """(velocity, acceleration) of the water at ``position`` NED [m] and time t [s], both NED
    [m/s, m/s^2] (linear theory, module docstring; above the mean surface: its values)."""
    d = max(float(position[2]), 0.0)
    psi = phases(c, float(position[0]), float(position[1]), t)
    fh, fv = _profiles(c, d)
    cos_p, sin_p = np.cos(psi), np.sin(psi)
    aw = c.amplitude * c.omega
    aww = aw * c.omega
    ct, st = np.cos(c.direction), np.sin(c.direction)
    uh = aw * fh * cos_p
    duh = aww * fh * sin_p
    vel = np.array([np.sum(uh * ct), np.sum(uh * st), -np.sum(aw * fv * sin_p)])
    acc = np.array([np.sum(duh * ct), np.sum(duh * st), np.sum(aww * fv * cos_p)])
    return vel, acc


def velocity_gradient(c: WaveComponents, position, t: float) -> np.ndarray:
    """G[i, j] = d u_i / d x_j (NED, 3 x 3) [1/s] of the linear field at ``position`` NED [m],
    time t [s] (dF_h/dd = -k F_v, dF_v/dd = -k F_h; above the mean surface: its values)."""
    d = max(float(position[2]), 0.0)
    psi = phases(c, float(position[0]), float(position[1]), t)
    fh, fv = _profiles(c, d)
    cos_p, sin_p = np.cos(psi), np.sin(psi)
    awk = c.amplitude * c.omega * c.k
    ct, st = np.cos(c.direction), np.sin(c.direction)
    hh = -awk * fh * sin_p           # d u_h / d(along-wave distance)
    hd = -awk * fv * cos_p           # d u_h / d d  (= d u_down / d(along-wave distance))
    g = np.empty((3, 3))
    g[0, 0], g[0, 1], g[0, 2] = np.sum(hh * ct * ct), np.sum(hh * ct * st), np.sum(hd * ct)
    g[1, 0], g[1, 1], g[1, 2] = g[0, 1], np.sum(hh * st * st), np.sum(hd * st)
    g[2, 0], g[2, 1], g[2, 2] = g[0, 2], g[1, 2], np.sum(awk * fh * sin_p)
    return g


def convective_acceleration(c: WaveComponents, position, t: float) -> np.ndarray:
    """(u . grad) u (NED) [m/s^2] at ``position`` NED [m], time t [s]: the part of the
    material acceleration Du/Dt that the local one leaves out (module docstring)."""
    vel, _ = kinematics(c, position, t)
    return velocity_gradient(c, position, t) @ vel


@dataclass(frozen=True)
class WaveBox:
    """The wall-sided box a surface craft's default wave excitation integrates over: length
    L, beam B (of the waterplane: B L = the craft's waterplane area), draft T [m], centred on the
    centreline at ``center_x`` [m, FRD] (the centre of flotation: a uniform rise of the water
    then lifts the craft without trimming it)."""

    length: float
    beam: float
    draft: float
    center_x: float = 0.0


@dataclass(frozen=True)
class ForceRao:
    """First-order wave excitation per unit wave amplitude from a vehicle file (e.g. a BEM
    code's output): ``frequencies`` (nw,) [rad/s] ascending, ``headings`` (nb,) [rad] ascending
    in [0, 2 pi) (the wave's direction of travel relative to the bow, clockwise: 0 following
    sea, pi head sea), ``amplitude`` and ``phase`` (6, nb, nw): |X_i| [N/m, N m/m] and arg X_i
    [rad] of the body-frame (FRD) force F_i = Re(a X_i e^{i psi}), psi the wave phase at the
    body origin. Linear interpolation; outside the frequency range the end values."""

    frequencies: np.ndarray
    headings: np.ndarray
    amplitude: np.ndarray
    phase: np.ndarray


def _i0(k, length):
    """int_{-L/2}^{L/2} e^{i k x} dx = L sinc(k L / 2) (real)."""
    x = 0.5 * k * length
    safe = np.where(np.abs(x) < 1e-6, 1.0, x)
    return length * np.where(np.abs(x) < 1e-6, 1.0 - x * x / 6.0, np.sin(safe) / safe)


def _i1(k, length):
    """int_{-L/2}^{L/2} x e^{i k x} dx = i J(k) with J real; returns J."""
    x = 0.5 * k * length
    safe = np.where(np.abs(k) < 1e-9, 1.0, k)
    exact = 2.0 * np.sin(x) / (safe * safe) - length * np.cos(x) / safe
    series = k * length ** 3 / 12.0 * (1.0 - x * x / 10.0)
    return np.where(np.abs(x) < 1e-3, series, exact)


def box_excitation(c: WaveComponents, box: WaveBox, rho: float, gravity: float, north: float,
                   east: float, heading: float, t: float) -> np.ndarray:
    """Froude-Krylov wrench (6, body FRD; surge, sway, yaw zero) [N, N m] of the incident waves
    on ``box`` at the body origin (north, east) [m] with ``heading`` [rad] at time t [s]:

      Z = -rho g e^{-kT} int eta dA,  K = -rho g e^{-kT} int y eta dA,
      M = rho g e^{-kT} int x eta dA  over the waterplane |x - x_c| < L/2, |y| < B/2 (body
      axes),

    with eta of each component integrated in closed form (sinc and its derivative)."""
    rel = c.direction - heading
    kx, ky = c.k * np.cos(rel), c.k * np.sin(rel)
    psi = phases(c, north, east, t) + kx * box.center_x    # the phase at the box's centre
    smith = c.amplitude * np.exp(-c.k * box.draft) * rho * gravity
    ix0, iy0 = _i0(kx, box.length), _i0(ky, box.beam)
    jx, jy = _i1(kx, box.length), _i1(ky, box.beam)
    cos_p, sin_p = np.cos(psi), np.sin(psi)
    # Re(e^{i psi} I0x I0y), Re(e^{i psi} (i Jx + x_c I0x) I0y) with Re(i J e^{i psi}) = -J sin
    area = np.sum(smith * ix0 * iy0 * cos_p)
    first_x = np.sum(smith * iy0 * (-jx * sin_p + box.center_x * ix0 * cos_p))
    first_y = np.sum(smith * -ix0 * jy * sin_p)
    return np.array([0.0, 0.0, -area, -first_y, first_x, 0.0])


def rao_excitation(c: WaveComponents, rao: ForceRao, north: float, east: float,
                   heading: float, t: float, cache: dict | None = None) -> np.ndarray:
    """Wrench (6, body FRD) [N, N m] of the vehicle file's force RAO for the components at
    the body origin (north, east) [m], ``heading`` [rad], time t [s]. ``cache``: a dict kept
    by the caller for the frequency interpolation (the components' frequencies do not
    change)."""
    key = id(c)
    table = None if cache is None else cache.get(key)
    if table is None:   # (6, nb, N) complex at the components' frequencies
        re = rao.amplitude * np.cos(rao.phase)
        im = rao.amplitude * np.sin(rao.phase)
        table = np.empty((6, rao.headings.size, c.omega.size), dtype=complex)
        for i in range(6):
            for j in range(rao.headings.size):
                table[i, j] = (np.interp(c.omega, rao.frequencies, re[i, j])
                               + 1j * np.interp(c.omega, rao.frequencies, im[i, j]))
        if cache is not None:
            cache[key] = table
    beta = np.mod(c.direction - heading, 2.0 * math.pi)
    beta = np.where(beta < rao.headings[0], beta + 2.0 * math.pi, beta)
    hs = np.append(rao.headings, rao.headings[0] + 2.0 * math.pi)
    j = np.clip(np.searchsorted(hs, beta, side="right") - 1, 0, rao.headings.size - 1)
    j1 = (j + 1) % rao.headings.size
    span = hs[j + 1] - hs[j]
    f = np.where(span > 0, (beta - hs[j]) / np.where(span > 0, span, 1.0), 0.0)
    cols = np.arange(c.omega.size)
    x = table[:, j, cols] * (1.0 - f) + table[:, j1, cols] * f
    z = c.amplitude * np.exp(1j * phases(c, north, east, t))
    return np.real(x @ z)


# ----------------------------------------------------------------------------- fast path
# The simulator evaluates the sea at the vehicle every update (100 Hz and more): the numpy
# functions above are the canonical ones (and what the tests check against closed forms);
# :func:`sea_at_fast` computes the same sums in one compiled loop (tested equal to them), as
# about forty numpy calls per update cost ~100x the integration they feed.

@jit(inline=True)
def _i0_scalar(k, length):
    x = 0.5 * k * length
    if abs(x) < 1e-6:
        return length * (1.0 - x * x / 6.0)
    return length * math.sin(x) / x


@jit(inline=True)
def _i1_scalar(k, length):
    x = 0.5 * k * length
    if abs(x) < 1e-3:
        return k * length ** 3 / 12.0 * (1.0 - x * x / 10.0)
    return 2.0 * math.sin(x) / (k * k) - length * math.cos(x) / k


@jit
def sea_at_fast(amplitude, omega, k, direction, phase, water_depth, north, east, depth, t,
                heading, box, rho_g, out):
    """Fast path of :func:`kinematics` at (north, east, depth) [m] (depth clamped at 0),
    :func:`elevation` at (north, east) and, when box[0] > 0 (box = (L, B, T, x_c) [m]),
    :func:`box_excitation` at ``heading`` [rad] with rho g = ``rho_g``, at time t [s], into
    out (16,): velocity NED (3), local acceleration NED (3), eta, the box wrench (6), the
    convective acceleration (u . grad) u NED (3) (:func:`convective_acceleration`)."""
    for j in range(16):
        out[j] = 0.0
    g00 = g01 = g02 = g11 = g12 = g22 = 0.0
    d = depth if depth > 0.0 else 0.0
    finite = water_depth < 1e300
    dd = d if d < water_depth else water_depth
    area = 0.0
    first_x = 0.0
    first_y = 0.0
    for i in range(amplitude.shape[0]):
        ki = k[i]
        ct, st = math.cos(direction[i]), math.sin(direction[i])
        psi = ki * (north * ct + east * st) - omega[i] * t + phase[i]
        c, s = math.cos(psi), math.sin(psi)
        a = amplitude[i]
        out[6] += a * c
        if finite and ki * water_depth <= 20.0:
            sh = math.sinh(ki * water_depth)
            fh = math.cosh(ki * (water_depth - dd)) / sh
            fv = math.sinh(ki * (water_depth - dd)) / sh
        else:
            fh = math.exp(-ki * d)
            fv = fh
        aw = a * omega[i]
        aww = aw * omega[i]
        uh = aw * fh * c
        duh = aww * fh * s
        out[0] += uh * ct
        out[1] += uh * st
        out[2] -= aw * fv * s
        out[3] += duh * ct
        out[4] += duh * st
        out[5] += aww * fv * c
        awk = aw * ki
        hh = -awk * fh * s
        hd = -awk * fv * c
        g00 += hh * ct * ct
        g01 += hh * ct * st
        g11 += hh * st * st
        g02 += hd * ct
        g12 += hd * st
        g22 += awk * fh * s
        if box[0] > 0.0:
            rel = direction[i] - heading
            kx, ky = ki * math.cos(rel), ki * math.sin(rel)
            pb = psi + kx * box[3]
            cb, sb = math.cos(pb), math.sin(pb)
            smith = a * math.exp(-ki * box[2]) * rho_g
            i0x, i0y = _i0_scalar(kx, box[0]), _i0_scalar(ky, box[1])
            area += smith * i0x * i0y * cb
            first_x += smith * i0y * (-_i1_scalar(kx, box[0]) * sb + box[3] * i0x * cb)
            first_y -= smith * i0x * _i1_scalar(ky, box[1]) * sb
    out[9] = -area
    out[10] = -first_y
    out[11] = first_x
    u0, u1, u2 = out[0], out[1], out[2]     # the gradient is symmetric (irrotational flow)
    out[13] = g00 * u0 + g01 * u1 + g02 * u2
    out[14] = g01 * u0 + g11 * u1 + g12 * u2
    out[15] = g02 * u0 + g12 * u1 + g22 * u2
