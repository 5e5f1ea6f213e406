"""The wire shaping every sink shares, without I/O: the fraction of full scale each channel's
command form carries, its limits in that one unit, and how an exception reads in health()."""
from __future__ import annotations

import numpy as np

from marine_sim.runtime.sink import Setpoints



def wire_fractions(sp: Setpoints, channels, slots) -> np.ndarray:
    """Per channel: the setpoint its command form carries as a fraction of full scale, sign
    flipped when ``reversed`` (NaN where the setpoints do not have that form).

    raw and pwm -> ``unit``, the ESC output of the vehicle file's ESC map (a pwm wire turns it
    back into a pulse with the same map, :meth:`marine_sim.actuators.parts.Esc.pulse`); duty ->
    ``duty``; rpm -> speed [rev/s] x 60 / full_scale [rpm]; current -> current [A] /
    full_scale [A]."""
    out = np.empty(len(channels))
    for k, (ch, i) in enumerate(zip(channels, slots)):
        if ch.command in ("raw", "pwm"):
            f = sp.unit[i]
        elif ch.command == "duty":
            f = sp.duty[i]
        elif ch.command == "rpm":
            f = sp.speed[i] * 60.0 / ch.full_scale
        else:
            f = sp.current[i] / ch.full_scale
        out[k] = -f if ch.reversed else f
    return out


def limit_fractions(f, prev, max_magnitude, max_slew, dt: float) -> np.ndarray:
    """Clamp to +-max_magnitude, then move at most max_slew x dt [full scale] from prev."""
    f = np.clip(f, -max_magnitude, max_magnitude)
    # inf x 0 is NaN, and a NaN step would pass every clip: no slew limit means no step bound
    slew = np.asarray(max_slew, dtype=float)
    step = np.full(slew.shape, np.inf)
    limited = np.isfinite(slew)
    step[limited] = slew[limited] * max(dt, 0.0)
    return np.clip(f, prev - step, prev + step)


def describe(exc: BaseException) -> str:
    """``exc`` with the causes a library wraps away ("Could not write to serial device
    (SerialTimeoutException: Write timeout)"), for health() and the logs."""
    text, cause = f"{type(exc).__name__}: {exc}", exc.__cause__ or exc.__context__
    while cause is not None:
        text += f" ({type(cause).__name__}: {cause})"
        cause = cause.__cause__
    return text
