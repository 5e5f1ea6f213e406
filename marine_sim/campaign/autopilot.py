"""Campaign scenarios with a real autopilot in every sample: ArduSub SITL flying the sampled
vehicle through the JSON link (:func:`marine_sim.autopilot.links.make_link` over a
:class:`~marine_sim.runtime.runner.Runner` built from the sample's draws, its clock the
autopilot's frames through ``Runner.external_step``).

``scenario: {type: ardusub_alt_hold, ...}`` (keys, defaults; times in sim seconds):

* ``depth`` 5 [m]: the ALT_HOLD depth target below the surface, sent as ALT_HOLD's altitude
  target -depth: ArduSub SITL zeroes its pressure sensor at boot on its home altitude, the
  surface (its own baro model, from the position we send; measured: with the vehicle floating
  at 0.13 m the estimate read 0.06-0.24 m);
* ``arm_time`` 45: when the ground station arms (forced) and selects ALT_HOLD (ArduSub's EKF
  takes its GPS from about 40 s on); until armed the vehicle is held at its start pose (a
  launch cradle, :meth:`~marine_sim.autopilot.plant.SimPlant.hold`: ArduSub re-zeroes its
  depth while disarmed whenever it reads above its zero, ``Sub::read_barometer``, and a heavy
  vehicle sinking through the boot would move the zero; its IMU reads a body at rest). The
  start pose is at the surface unless the spec sets ``initial.z``: floating, or a heavy hull
  held just awash (:func:`marine_sim.core.restoring.launch_depth`), where ArduSub zeroes;
* ``hold_settle`` 25, ``hold_window`` 10: after ALT_HOLD engages, the depth target is sent and
  the vehicle given ``hold_settle`` s to reach it; the hold metrics cover the next
  ``hold_window`` s;
* ``step`` 1 [m] (down; negative: up) at the end of the hold window, then ``step_duration`` 30
  s; ``band`` 0.15: the settling band as a fraction of |step|;
* ``frame_rate`` 1200 [Hz]: SITL's physics frames per second (``SIM_RATE_HZ``, written to the
  sample's own parameter file, read after ``MARINE_SIM_ARDUSUB_DEFAULTS``; 1200 is SITL's
  default, ArduSub's main loop runs at 400 Hz);
* ``speedup`` 100: SITL's ``--speedup`` (in lockstep the autopilot waits for each physics
  reply, so this only caps its rate); ``timeout`` 900 [s wall] per sample, ``stall_timeout``
  120 [s wall] without a frame: past either the sample's row says so and SITL is killed;
* ``parameters``: autopilot parameters drawn per sample ``{PSC_POSZ_P: {dist: uniform, low:
  1, high: 5}, ATC_ANG_YAW_P: 4.5}``, columns ``ap.NAME``; set with PARAM_SET during boot and
  confirmed by the autopilot's PARAM_VALUE before arming (a name it does not know fails the
  sample).

Metrics (true state of the simulated vehicle, sampled every 0.05 s): ``hold_depth_error``
[m] mean depth - target over the hold window, ``hold_depth_sigma`` [m] its standard
deviation; ``hold_sensed_depth_error`` [m] the same of the autopilot's own depth estimate
(GLOBAL_POSITION_INT at 10 Hz): the controller's share of the error, the rest is the depth
sensor's (SITL's baro model takes 1024 kg/m^3 x 9.80665 m/s^2 per metre, ArduSub's reading
9800 Pa per metre x ``BARO_SPEC_GRAV``, so at ``BARO_SPEC_GRAV`` 1 the vehicle sits at 9800 /
(1024 x 9.80665) = 0.9759 of the target depth); ``heading_error_max`` / ``heading_error_rms`` [deg]: heading minus the heading at
ALT_HOLD engagement (which ALT_HOLD holds with sticks neutral), from the depth target on to the
end; after the step, between the response's own levels (the hold window's mean depth and the
last ``hold_window`` s's): ``step_overshoot`` [m] beyond the final level, ``step_rise_time``
[s] (10-90 %), ``step_settling_time`` [s] (until the depth stays within band x the change of
the final level; nan if it never does), ``step_depth_error`` [m] mean error and ``step_depth_sigma`` [m] over the
last ``hold_window`` s; ``wall_s`` [s] the sample's wall time.

A sample whose SITL exits, stalls, times out, or refuses a parameter, arming or the mode gets
a row whose ``error`` names what happened (counted as failed in the summary); the SITL process
is killed at the end of every sample, whatever happened. A worker without the binary
(``MARINE_SIM_ARDUSUB_SITL``) raises one line (:class:`marine_sim.autopilot.sitl.SitlUnavailable`).
Each worker process claims an instance slot once (:class:`marine_sim.autopilot.sitl.
InstanceSlot`): its own ``-I N`` and ports, no two workers alike.
"""
from __future__ import annotations

import math
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from marine_sim.campaign.autopilot_spec import (PARAM_PREFIX, SCENARIOS, UNITS,  # noqa: F401
                                               is_autopilot)

TRACE_PERIOD = 0.05          # s of sim time between recorded samples
GCS_PERIOD = 0.05            # s of sim time between ground-station turns (MANUAL_CONTROL)
RETRY = 1.0                  # s of sim time between resends of an unconfirmed request
CONFIRM = 10.0               # s of sim time a mode/arm/parameter may take to be confirmed
ALT_HOLD = 2                 # ArduSub custom mode


# ------------------------------------------------------------------------------ running
class SampleFailed(Exception):
    """The sample ran into something the row reports (``kind``: SitlDied, SitlTimeout, ...)."""

    def __init__(self, kind: str, text: str):
        super().__init__(text)
        self.kind = kind


_SLOT = None          # this process's instance slot (claimed at its first sample)


def worker_slot():
    """This process's :class:`~marine_sim.autopilot.sitl.InstanceSlot` (claimed once)."""
    global _SLOT
    from marine_sim.autopilot.sitl import InstanceSlot

    if _SLOT is None:
        _SLOT = InstanceSlot.claim()
    return _SLOT


def run_sample(spec, index: int) -> dict:
    """The result row of sample ``index`` (module docstring); SitlUnavailable when this
    process has no binary."""
    from marine_sim.autopilot.sitl import ardusub_binary
    from marine_sim.campaign.sample import draw, sample_seed
    from marine_sim.errors import MarineSimError

    # the worker's own problems stop the campaign in one line: no binary, no free instance
    binary, defaults = ardusub_binary()
    instance = worker_slot().instance
    values = draw(spec, index)
    row = {"sample": index, "seed": sample_seed(spec.seed, index), **values, "error": ""}
    t0 = time.monotonic()
    metrics: dict = {}
    try:
        metrics = _fly(spec, values, row["seed"], binary, defaults, instance)
    except SampleFailed as exc:
        row["error"] = f"{exc.kind}: {exc}"
    except (MarineSimError, OSError, ValueError) as exc:   # e.g. a drawn vehicle file invalid
        row["error"] = f"{type(exc).__name__}: {exc}"
    metrics["wall_s"] = time.monotonic() - t0
    row.update({m: float(metrics.get(m, math.nan)) for m in spec.metrics})
    return row


def _runner(spec, values, seed):
    from marine_sim.campaign.sample import build
    from marine_sim.autopilot.links import AUTOPILOT_RUNNER_RATE
    from marine_sim.core.restoring import launch_depth
    from marine_sim.runtime.runner import Runner, RunnerConfig

    vehicle, env, x0 = build(spec, values, seed)
    if "init.z" not in values:
        # launched at the surface, where ArduSub zeroes its depth at boot: a heavy vehicle
        # held with its hull just awash (build's rest depth, 1 m deeper, would zero the gauge
        # there and every depth target with it)
        x0[2] = launch_depth(vehicle.hull, env.gravity, env.water_density)
    cfg = RunnerConfig(rate=AUTOPILOT_RUNNER_RATE, integration_step=spec.integration_step,
                       real_time_factor=0.0, seed=seed % 2 ** 32,
                       current=tuple(env.current_ned), water_density=env.water_density,
                       initial_pose=tuple(float(v) for v in x0[:6]))
    return Runner(vehicle, cfg)


def _fly(spec, values, seed, binary, defaults, instance) -> dict:
    from marine_sim.autopilot.links import LinkOptions, ardupilot_ports, make_link
    from marine_sim.autopilot.sitl import ArduSubProcess

    sc = spec.scenario
    params = {k[len(PARAM_PREFIX):]: v for k, v in values.items() if k.startswith(PARAM_PREFIX)}
    runner = _runner(spec, values, seed)
    link, _ = make_link("ardupilot", runner, LinkOptions(instance=instance, seed=seed % 2 ** 32))
    workdir = tempfile.mkdtemp(prefix=f"marine_sim_ardusub{instance}_")
    proc = gcs = None
    try:
        # the sample's own parameter file after the binary's: its physics frame rate
        own = Path(workdir) / "sample.parm"
        own.write_text(f"SIM_RATE_HZ {int(round(sc['frame_rate']))}\n")
        proc = ArduSubProcess(binary, instance, workdir, speedup=sc["speedup"],
                              defaults=[f for f in (defaults, own) if f])
        flight = _Flight(sc, params, link, proc, ardupilot_ports(instance)["mavlink"][1])
        gcs = flight.gcs
        return flight.run()
    finally:
        if gcs is not None:
            gcs.close()
        if proc is not None:
            proc.stop()
        link.close()
        shutil.rmtree(workdir, ignore_errors=True)


class _Flight:
    """One sample's lockstep loop: the JSON link's frames, the ground station's turns on sim
    time, the phases (boot + parameters, arm + ALT_HOLD, hold, step) and the trace."""

    def __init__(self, sc, params, link, proc, mavlink_port):
        from marine_sim.autopilot.sitl import Gcs
        from marine_sim.errors import MarineSimError

        self.sc, self.params, self.link, self.proc = sc, params, link, proc
        self.plant = link.plant
        start = time.monotonic()
        self.deadline = start + sc["timeout"]
        try:
            self.gcs = Gcs(mavlink_port, timeout=min(60.0, sc["timeout"]), alive=proc.alive)
        except MarineSimError as exc:
            if not proc.alive():
                self._fail("SitlDied", f"ardusub exited with code {proc.returncode}")
            raise SampleFailed("SitlTimeout", str(exc)) from None
        self.trace: list = []           # (t, depth, yaw)
        self._next_trace = 0.0
        # held at the start pose until armed (a launch cradle): ArduSub zeroes its depth
        # while disarmed, so a heavy vehicle sinking through the boot would move the zero;
        # its IMU reads a body at rest meanwhile, as the EKF's boot expects
        self.plant.hold()

    def _fail(self, kind, what):
        raise SampleFailed(kind, f"{what} at sim t {self.plant.t:.2f} s"
                           + (f" (ardusub: {self.proc.tail(2)})" if kind == "SitlDied" else ""))

    def _advance_to(self, t_end: float, on_turn=None) -> None:
        """Serve frames until sim time ``t_end``; a ground-station turn every GCS_PERIOD."""
        link, plant, sc = self.link, self.plant, self.sc
        last_frame = time.monotonic()
        next_turn = plant.t
        while plant.t < t_end - 1e-9:
            if link.poll(0.2):
                last_frame = time.monotonic()
                if plant.t >= self._next_trace - 1e-9:
                    x = plant.sim.state_vector
                    self.trace.append((plant.t, float(x[2]), float(plant.euler()[2])))
                    self._next_trace += TRACE_PERIOD
                if plant.t >= next_turn:
                    if time.monotonic() > self.deadline:
                        self._fail("SitlTimeout", f"the sample ran past its {sc['timeout']:g} s "
                                   "wall")
                    self.gcs.drain()
                    self._turn()
                    if on_turn is not None:
                        on_turn()
                    next_turn = plant.t + GCS_PERIOD
                continue
            now = time.monotonic()
            if not self.proc.alive():
                self._fail("SitlDied", f"ardusub exited with code {self.proc.returncode}")
            if now > self.deadline:
                self._fail("SitlTimeout", f"the sample ran past its {sc['timeout']:g} s wall")
            if now - last_frame > sc["stall_timeout"]:
                self._fail("SitlTimeout", f"no frame from ardusub for {sc['stall_timeout']:g} s "
                           "wall")

    def _turn(self) -> None:
        """Every ground-station turn: a heartbeat each second of sim time, neutral sticks
        (ArduSub's pilot-input failsafe wants MANUAL_CONTROL within FS_PILOT_TIMEOUT)."""
        t = self.plant.t
        if t >= getattr(self, "_next_hb", 0.0):
            self.gcs.send_heartbeat()
            self._next_hb = t + 1.0
        if self.gcs.heartbeat is not None:
            self.gcs.sticks(0, 0, 500, 0)

    def _until(self, done, send, what, kind="SitlRefused") -> None:
        """Serve frames, calling ``send`` every RETRY s of sim time, until ``done()``; past
        CONFIRM s of sim time the sample fails naming ``what``."""
        t_end = self.plant.t + CONFIRM
        state = {"next": self.plant.t}

        def turn():
            if self.plant.t >= state["next"] and not done():
                send()
                state["next"] = self.plant.t + RETRY
        while not done():
            if self.plant.t >= t_end:
                self._fail(kind, f"{what} not confirmed within {CONFIRM:g} s")
            self._advance_to(min(t_end, self.plant.t + GCS_PERIOD), turn)

    def run(self) -> dict:
        sc, gcs = self.sc, self.gcs
        self._until(lambda: gcs.heartbeat is not None, lambda: None, "a heartbeat",
                    kind="SitlTimeout")
        gcs.request_position()
        for name, value in self.params.items():
            self._until(lambda n=name, v=value: n in gcs.params and
                        math.isclose(gcs.params[n], v, rel_tol=1e-6, abs_tol=1e-6),
                        lambda n=name, v=value: gcs.param_set(n, v),
                        f"PARAM_SET {name} = {value:g} (a name this ArduSub does not "
                        "know, or a value the parameter cannot hold)")
        self._advance_to(sc["arm_time"])
        self._until(lambda: gcs.mode == ALT_HOLD, lambda: gcs.set_mode(ALT_HOLD), "ALT_HOLD")
        self._until(lambda: gcs.armed, gcs.arm, "arming")
        self.plant.release()            # ALT_HOLD flies it from here
        t_hold = self.plant.t
        psi_hold = self.plant.euler()[2]
        target = sc["depth"]

        def send_target(depth):
            state = {"next": self.plant.t}

            def turn():   # resent: ALT_HOLD re-targets its position once after engaging
                if self.plant.t >= state["next"]:
                    gcs.depth_target(-depth, int(self.plant.t * 1000))
                    state["next"] = self.plant.t + RETRY
            return turn
        self._advance_to(t_hold + sc["hold_settle"] + sc["hold_window"], send_target(target))
        t_step = self.plant.t
        target2 = target + sc["step"]
        self._advance_to(t_step + sc["step_duration"], send_target(target2))
        if gcs.mode != ALT_HOLD or not gcs.armed:
            self._fail("SitlRefused", f"left ALT_HOLD or disarmed (mode {gcs.mode}, armed "
                       f"{gcs.armed}; texts {gcs.texts[-3:]})")
        return metrics(np.array(self.trace), sc, t_hold, psi_hold, target, t_step, target2,
                       np.array(gcs.depths).reshape(-1, 2))


def metrics(trace: np.ndarray, sc: dict, t_hold: float, psi_hold: float, target: float,
            t_step: float, target2: float, sensed=None) -> dict:
    """The scenario's metrics (module docstring) from a trace of rows (t [s], depth [m], yaw
    [rad]): ALT_HOLD engaged at ``t_hold`` with heading ``psi_hold``, depth ``target`` [m]
    until ``t_step``, then ``target2``; ``sensed``: rows (t [s], the autopilot's depth [m])."""
    from marine_sim.campaign.closed_loop import wrap
    from marine_sim.campaign.manoeuvres import step_response

    t, z, psi = trace[:, 0], trace[:, 1], trace[:, 2]
    w = sc["hold_window"]
    hold = (t >= t_step - w - 1e-9) & (t < t_step - 1e-9)
    after = t >= t_hold - 1e-9
    err_psi = np.degrees(np.abs(wrap(psi[after] - psi_hold)))
    step = t >= t_step - 1e-9
    last = t >= t[-1] - w + 1e-9
    # the response between its own levels (the hold window's mean depth, the last window's):
    # a steady offset from the target (the depth sensor's, below) is step_depth_error's
    level0, level1 = float(np.mean(z[hold])), float(np.mean(z[last]))
    resp = step_response(t[step], z[step], t_step, level0, level1, sc["band"])
    sensed = np.zeros((0, 2)) if sensed is None else np.asarray(sensed, dtype=float)
    in_hold = (sensed[:, 0] >= t_step - w - 1e-9) & (sensed[:, 0] < t_step - 1e-9)
    return {"hold_depth_error": float(np.mean(z[hold]) - target),
            "hold_depth_sigma": float(np.std(z[hold])),
            "hold_sensed_depth_error": (float(np.mean(sensed[in_hold, 1]) - target)
                                        if in_hold.any() else math.nan),
            "heading_error_max": float(np.max(err_psi)),
            "heading_error_rms": float(np.sqrt(np.mean(err_psi ** 2))),
            "step_overshoot": resp["overshoot"], "step_rise_time": resp["rise_time"],
            "step_settling_time": resp["settling_time"],
            "step_depth_error": float(np.mean(z[last]) - target2),
            "step_depth_sigma": float(np.std(z[last]))}
