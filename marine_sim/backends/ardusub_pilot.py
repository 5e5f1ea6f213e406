"""ArduSub's pilot-input chain without I/O (no pymavlink, no sockets), forward and inverse,
and the RC_CHANNELS_OVERRIDE values. (The pulse of a wire fraction is the vehicle
file's ESC map, :meth:`marine_sim.actuators.parts.Esc.pulse`: the one map the hull uses.)

ArduSub's chain from a MANUAL_CONTROL message to the motor pulses (ArduSub 4.1,
``ArduSub/joystick.cpp``, ``ArduSub/control_manual.cpp``, ``AP_Motors6DOF.cpp``):

* sticks x, y, r in -1000..1000 and z in 0..1000 (500 neutral) become RC overrides with
  ``rpyScale = 0.4 gain`` and ``throttleScale = 0.8 gain JS_THR_GAIN``, i.e. the motor inputs
  forward = gain x/1000, lateral = gain y/1000, throttle = gain JS_THR_GAIN (z - 500)/500,
  yaw = gain (ACRO_YAW_P / 3.375) r/1000 (roll and pitch stay at trim: MANUAL_CONTROL has no
  axis for them);
* the vectored 6-DOF mixer sums them with each motor's factors, the vertical (roll, pitch,
  throttle) and the horizontal (yaw, forward, lateral) groups each normalised by their largest
  magnitude when it exceeds 1, times MOT_n_DIRECTION, clipped to +-1;
* pulse = 1500 + 400 out, clamped to 1100..1900 (``AP_Motors6DOF::calc_thrust_to_pwm``,
  the throttle radio range at its defaults): ArduSub's own output law, which the sticks are
  solved for; what an ESC makes of the pulse is the vehicle file's ESC map.

``gain`` is the pilot gain at boot: JS_GAIN_DEFAULT clamped to [JS_GAIN_MIN, JS_GAIN_MAX]
(the firmware's own choice when JS_GAIN_STEPS > 1 and the default is outside that range),
then to [0.1, 1]. :func:`sticks_for_outputs` inverts the chain so the autopilot's pulses are
the ones the simulated hull's allocation asked for.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# ArduSub's motor output law pulse = 1500 + 400 out (AP_Motors6DOF.cpp; out is clipped to +-1)
ARDUSUB_NEUTRAL_US, ARDUSUB_SCALE_US = 1500.0, 400.0
ACRO_YAW_P_BUILT_IN = 3.375    # ArduSub/config.h ACRO_YAW_P: the yaw input scales by param/this

# AP_Motors6DOF::setup_motors, SUB_FRAME_VECTORED_6DOF (FRAME_CONFIG 2): per motor (1-based)
# the factors (roll, pitch, yaw, throttle, forward, lateral)
ARDUSUB_FRAMES = {
    "vectored_6dof": {1: (0, 0, 1, 0, -1, 1), 2: (0, 0, -1, 0, -1, -1),
                      3: (0, 0, -1, 0, 1, 1), 4: (0, 0, 1, 0, 1, -1),
                      5: (1, -1, 0, -1, 0, 0), 6: (-1, -1, 0, -1, 0, 0),
                      7: (1, 1, 0, -1, 0, 0), 8: (-1, 1, 0, -1, 0, 0)},
}
# the pilot-input parameters the inverse needs, read from the autopilot (PARAM_REQUEST_READ)
GAIN_PARAMS = ("JS_GAIN_DEFAULT", "JS_GAIN_MIN", "JS_GAIN_MAX", "JS_GAIN_STEPS", "JS_THR_GAIN",
               "ACRO_YAW_P")
FAILSAFE_PARAMS = ("FS_PILOT_INPUT", "FS_PILOT_TIMEOUT")


def ardusub_outputs(pulses) -> np.ndarray:
    """ArduSub's mixer outputs (-1..1) that put ``pulses`` [us] on its motor outputs (its law
    1500 + 400 out); a pulse beyond 1100..1900 asks for more than it can give."""
    return (np.asarray(pulses, dtype=float) - ARDUSUB_NEUTRAL_US) / ARDUSUB_SCALE_US


def rc_override_channels(servos, values) -> list:
    """RC_CHANNELS_OVERRIDE's 18 values: pulse [us] on each driven channel (``servos``,
    1-based), UINT16_MAX on the other channels 1-8 and 0 on 9-18 (both mean "ignore")."""
    chans = [65535] * 8 + [0] * 10
    for servo, p in zip(servos, values):
        chans[servo - 1] = int(round(p))
    return chans


def pilot_gain(params: dict) -> float:
    """ArduSub's boot pilot gain from JS_GAIN_DEFAULT / _MIN / _MAX / _STEPS (joystick.cpp)."""
    default, lo, hi = params["JS_GAIN_DEFAULT"], params["JS_GAIN_MIN"], params["JS_GAIN_MAX"]
    steps = max(1, int(params["JS_GAIN_STEPS"]))
    if steps == 1 or lo - 0.01 < default < hi + 0.01:
        gain = min(max(default, lo), hi)
    else:
        gain = lo + (steps // 2 - 1) * (hi - lo) / (steps - 1)
    return min(max(gain, 0.1), 1.0)


@dataclass(frozen=True)
class PilotChain:
    """ArduSub's MANUAL_CONTROL -> motor output chain for the motors ``motors`` (1-based, the
    thrusters' servo numbers under the default SERVOn_FUNCTION = Motor n) of ``frame``.

    ``scale`` is the stick -> mixer input gain per axis (forward, lateral, throttle, yaw);
    ``direction`` MOT_n_DIRECTION per motor."""

    frame: str
    motors: tuple
    scale: np.ndarray
    direction: np.ndarray

    @classmethod
    def from_params(cls, frame: str, motors, params: dict) -> "PilotChain":
        g = pilot_gain(params)
        scale = np.array([g, g, g * params["JS_THR_GAIN"],
                          g * params["ACRO_YAW_P"] / ACRO_YAW_P_BUILT_IN])
        direction = np.array([params.get(f"MOT_{m}_DIRECTION", 1.0) for m in motors], float)
        return cls(frame, tuple(motors), scale, direction)

    def factors(self) -> np.ndarray:
        """(motors x 6) roll, pitch, yaw, throttle, forward, lateral factors."""
        table = ARDUSUB_FRAMES[self.frame]
        return np.array([table.get(m, (0,) * 6) for m in self.motors], dtype=float)

    def outputs(self, sticks) -> np.ndarray:
        """Motor outputs in [-1, 1] (pulse = 1500 + 400 out) for MANUAL_CONTROL (x, y, z, r)."""
        x, y, z, r = sticks
        fwd, lat, thr, yaw = self.scale * np.array([x / 1000, y / 1000, (z - 500) / 500,
                                                    r / 1000])
        f = self.factors()
        vertical = thr * f[:, 3]                   # roll and pitch at trim (0)
        horizontal = yaw * f[:, 2] + fwd * f[:, 4] + lat * f[:, 5]
        out = vertical / max(1.0, np.max(np.abs(vertical), initial=0.0)) \
            + horizontal / max(1.0, np.max(np.abs(horizontal), initial=0.0))
        return np.clip(self.direction * out, -1.0, 1.0)

    def sticks_for_outputs(self, wanted) -> tuple:
        """MANUAL_CONTROL (x, y, z, r) whose motor outputs come closest (least squares) to
        ``wanted`` (per motor, [-1, 1]), and the largest |error| [us] left once the sticks are
        clipped to their range and rounded: what this mixer cannot produce."""
        f = self.factors()
        # output = direction * (axis factors @ (scale * stick)) below saturation
        a = self.direction[:, None] * f[:, [4, 5, 3, 2]] * self.scale[None, :]
        s, *_ = np.linalg.lstsq(a, np.asarray(wanted, dtype=float), rcond=None)
        s = np.clip(s, -1.0, 1.0)
        sticks = (int(round(1000 * s[0])), int(round(1000 * s[1])),
                  int(round(500 + 500 * s[2])), int(round(1000 * s[3])))
        error = ARDUSUB_SCALE_US * np.max(np.abs(self.outputs(sticks) - wanted), initial=0.0)
        return sticks, float(error)
