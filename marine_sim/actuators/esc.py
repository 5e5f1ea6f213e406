"""The ESC pulse law, written once: pulse [us] <-> normalised ESC output u in [-1, 1].

An ESC with window ``pwm_min < neutral < pwm_max`` and ``deadband`` [us] each side of neutral
outputs (pulse clamped to the window)

    u = 0                                                   |pulse - neutral| <= deadband
    u = (pulse - neutral - deadband) / (pwm_max - neutral - deadband)   above
    u = (pulse - neutral + deadband) / (neutral - pwm_min - deadband)   below

(a pulse <= 0 is no pulse: u = 0), and the pulse of an output u is the inverse (neutral for u = 0). The hull's actuator kernels
(:func:`marine_sim.actuators.kernel.esc_unit`, the inverse chain's
:func:`marine_sim.actuators.steady_kernel.pwm_for_unit`) and every wire that carries pulses
(through :meth:`marine_sim.actuators.parts.Esc.pulse`) call these two functions, so the
thruster on the bench and the simulated one read a pulse the same way.
"""
from __future__ import annotations

from marine_sim.jit import jit


@jit(inline=True)
def unit_of_pulse(pwm, pwm_min, neutral, pwm_max, deadband):
    """Normalised output u in [-1, 1] of pulse ``pwm`` [us] (clamped to the window); pwm <= 0
    means "no pulse" (a disabled output): the ESC stops, u = 0."""
    if pwm <= 0.0:
        return 0.0
    p = min(max(pwm, pwm_min), pwm_max)
    d = p - neutral
    if d > deadband:
        return (d - deadband) / (pwm_max - neutral - deadband)
    if d < -deadband:
        return (d + deadband) / (neutral - pwm_min - deadband)
    return 0.0


@jit(inline=True)
def pulse_of_unit(u, pwm_min, neutral, pwm_max, deadband):
    """Pulse [us] whose output is u (the inverse of :func:`unit_of_pulse`; u = 0: neutral)."""
    if u > 0.0:
        return neutral + deadband + u * (pwm_max - neutral - deadband)
    if u < 0.0:
        return neutral - deadband + u * (neutral - pwm_min - deadband)
    return neutral
