"""The ROS-free runner, command buffer, lockstep gate and parameter validation (no DDS)."""
import math
import threading
import time

import numpy as np
import pytest

from marine_sim.runtime.sink import SimSink, ThrusterReport
from marine_sim.runtime.commands import (CommandBuffer, check_command, clamp_command,
                                           neutral_command, saturated_thrusters,
                                           thruster_limits)
from marine_sim.core.restoring import launch_depth, rest_depth
from marine_sim.runtime.pacing import LockstepGate
from marine_sim.runtime.runner import Runner, RunnerConfig
from marine_sim.vehicle.file import load_vehicle, shipped_vehicles

G, RHO = 9.81, 1025.0


def runner(vehicle="uris", **kw):
    cfg = dict(rate=100.0, integration_step=0.01, real_time_factor=0.0,
               events={"odometry": 2, "imu": 1, "depth": 10})
    cfg.update(kw)
    return Runner(load_vehicle(vehicle), RunnerConfig(**cfg))


def test_command_buffer_times_out_to_neutral():
    buf = CommandBuffer([1500.0, 1500.0])
    buf.set_all([1600.0, 1400.0], 1.0)
    vals, live, expiry = buf.effective(1.2, 0.5)
    assert vals.tolist() == [1600.0, 1400.0] and live.all() and expiry == 1.5
    vals, live, _ = buf.effective(1.6, 0.5)
    assert vals.tolist() == [1500.0, 1500.0] and not live.any()
    assert buf.age(2.0) == pytest.approx(1.0)
    buf.clear()
    assert buf.age(2.0) == math.inf


def test_pwm_past_the_esc_range_is_clamped_garbage_refused_and_no_pulse_kept():
    act = load_vehicle("bluerov2_heavy").actuators
    lim = thruster_limits(act, "pwm")      # [1100, 1900] us: 800 us wide
    # farther outside than the range is wide (below 300 or above 2700 us): not a command
    for bad in (1.0, 299.0, 2701.0, -5.0, math.nan, math.inf):
        assert check_command([bad] + [1500.0] * 7, lim)[1] is not None, bad
    for sent, applied in ((300.0, 1100.0), (1000.0, 1100.0), (1099.9, 1100.0),
                          (1900.1, 1900.0), (2000.0, 1900.0), (2700.0, 1900.0)):
        a, problem = check_command([sent] + [1500.0] * 7, lim)
        assert problem is None and a[0] == sent            # well formed: as sent
        c, clamped = clamp_command(a, lim)
        assert c[0] == applied and clamped.tolist() == [True] + [False] * 7, sent
    for good in (0.0, 1100.0, 1500.0, 1900.0):            # 0 = no pulse, never clamped
        c, clamped = clamp_command(check_command([good] + [1500.0] * 7, lim)[0], lim)
        assert c[0] == good and not clamped.any(), good
    assert check_command([1500.0] * 7, lim)[1].startswith("expected 8 values")
    assert neutral_command(act, "pwm").tolist() == [1500.0] * 8


def _full_speed_force(act, i, va):
    """The force on the hull [N] of thruster i at its forward speed limit (the file's 20 rev/s
    for URIS) and advance speed va: the forward propeller model, not the limit code."""
    from marine_sim.actuators import inverse

    return inverse.force_for_speed(act, i, act.thrusters[i].limits.speed[0], va)


def test_a_thrust_command_over_the_limit_is_clamped_counted_and_moves_the_vehicle():
    """URIS [21, 21, 0, 0] N (the limit at rest is 20.6 N forward) used to be refused, leaving
    the vehicle to coast; clamped, it surges, and each clamp is counted for its thruster."""
    r = runner(command_timeout=0.0, duration=5.0)
    act = r.act
    assert r.submit_thrusters([21.0, 21.0, 0.0, 0.0]) is None
    assert r.submit_thrusters([21.0], 0) is None                    # one thruster's topic
    assert r.inputs.clamped_thrusters.tolist() == [2, 1, 0, 0] and not r.rejected
    r.run()
    applied = r.applied_thrusters
    # the command was clamped at rest (the first state the runner noted), to the bollard force
    assert applied[0] == pytest.approx(_full_speed_force(act, 0, 0.0), rel=1e-9)
    assert applied[0] < 21.0
    assert r.sim.state.nu[0] > 0.2                       # it surges (was 0.002 m/s refused)
    assert r.submit_thrusters([1e9, 0, 0, 0]) is not None and r.rejected["thrusters"] == 1


def test_the_thrust_limit_follows_the_advance_speed():
    """REMUS 100's propeller (K_T falling with the advance ratio) pushes less with water
    flowing into it: a command over the limit is clamped to what it gives at that speed."""
    r = runner("remus100")
    nu = np.zeros(6)
    nu[0] = 1.0                                           # 1 m/s ahead: water into the prop
    r.sim.reset(position=(0.0, 0.0, 2.0), nu=nu)
    r.inputs.note_state(r.sim.state)
    va = r.sim.advance_speeds()
    assert va[0] > 0.5
    assert r.submit_thrusters([150.0]) is None
    got = r.inputs.thrusters.values
    assert got[0] == pytest.approx(_full_speed_force(r.act, 0, va[0]), rel=1e-9)
    assert got[0] < _full_speed_force(r.act, 0, 0.0) - 10.0     # well below the bollard force
    assert r.inputs.clamped_thrusters.tolist() == [1]
    assert "garbage" in r.submit_thrusters([1000.0])              # 1 kN: not a command


def test_saturation_is_at_the_limit_of_what_the_thruster_gives_in_every_mode():
    act = load_vehicle("bluerov2_heavy").actuators
    va = np.zeros(8)
    assert saturated_thrusters(act, [1900, 1100] + [1500] * 6, "pwm", va) == ["t1", "t2"]
    lo, hi = thruster_limits(act, "thrust").lo, thruster_limits(act, "thrust").hi
    cmd = [hi[0], lo[1], hi[2], lo[3], 0, 0, 0, 0]
    assert saturated_thrusters(act, cmd, "thrust", va) == ["t1", "t2", "t3", "t4"]
    assert saturated_thrusters(act, [1, -1, 0.5, 0, 0, 0, 0, 0], "normalized", va) == \
        ["t1", "t2"]


def test_runner_steps_between_events_and_times_out_commands():
    r = runner(command_timeout=0.5, duration=1.0)
    ticks = []
    r.add_hook(lambda t: ticks.append((t.k, sorted(t.due))))
    assert r.submit_thrusters([10.0, 10.0, 0.0, 0.0]) is None
    assert r.submit_thrusters([1e9, 0, 0, 0]) is not None and r.rejected["thrusters"] == 1
    r.run()
    assert r.k == 100 and ticks[0] == (1, ["imu"]) and (10, ["depth", "imu", "odometry"]) \
        in ticks
    assert r.applied_thrusters.tolist() == [0.0] * 4           # timed out at 0.5 s
    assert r.command_ages()["thrusters"] == pytest.approx(1.0)
    assert r.commands_timed_out()


def test_each_thruster_entry_has_its_own_age():
    r = runner()
    r.submit_thrusters([1.0], index=1)
    r.t = 0.25
    r.submit_thrusters([2.0], index=3)
    r.t = 1.0
    assert r.inputs.thruster_ages(r.t).tolist() == [math.inf, 1.0, math.inf, 0.75]
    assert r.command_ages()["thrusters"] == 0.75               # the newest entry


def test_an_old_source_beside_a_live_one_is_not_a_timeout():
    r = runner(command_timeout=0.5)
    assert not r.commands_timed_out()                          # nothing given yet
    assert r.commands_timed_out({"thrusters": 0.6, "fins": math.inf, "wrench": math.inf})
    assert not r.commands_timed_out({"thrusters": 0.1, "fins": 2.0, "wrench": 9.0})
    r.command_timeout = 0.0                                    # never times out
    assert not r.commands_timed_out({"thrusters": 9.0, "fins": 9.0, "wrench": 9.0})


class RecordingSink(SimSink):
    """Every write with the monotonic time it came and its sim time."""

    def __init__(self, names):
        super().__init__(tuple(names))
        self.log = []

    def write(self, setpoints, t):
        super().write(setpoints, t)
        self.log.append((time.monotonic(), t, setpoints))


def test_a_simulator_behind_the_clock_still_sends_neutral_on_time():
    """A simulator running at 1/25 of real time (its wall clock advances 25 ms per 1 ms step): a
    command given once at the first tick (t = 1 ms) stays live for the hull (sim age <= 20 ms,
    timeout 110 ms) while the wire, timed on the wall clock, gets it for 4 steps (25..100 ms old) and
    neutral from then on."""
    wall = [0.0]
    r = Runner(load_vehicle("uris"), RunnerConfig(
        rate=1000.0, integration_step=0.001, real_time_factor=0.0, command_timeout=0.11,
        duration=0.021, events={"odometry": 1, "sink": 1}), clock=lambda: wall[0])
    r.sink = sink = RecordingSink(r.act.thruster_names)
    sink.arm(True)

    def slow_wall_clock(tick):
        if tick.k == 1:                           # the first tick: after the first step
            assert r.submit_thrusters([10.0, 10.0, 0.0, 0.0]) is None
        wall[0] += 0.025
    r.add_hook(slow_wall_clock)
    r.run()
    assert r.applied_thrusters.tolist() == [10.0, 10.0, 0.0, 0.0]       # the hull: sim time
    wire = [sp.thrust[0] for _w, t, sp in sink.log if t > 0.0015]         # after the command
    assert wire == [10.0] * 4 + [0.0] * 16
    assert r.wall_timeouts == 16


@pytest.mark.parametrize("mode, commands", [
    ("thrust", [-20.0, -10.0, -4.0, 0.0, 4.0, 10.0, 15.0, 20.0]),
    ("pwm", [1100.0, 1300.0, 1460.0, 1500.0, 1540.0, 1700.0, 1800.0, 1900.0]),
])
def test_setpoints_hold_the_speed_their_command_settles_to(mode, commands):
    """Every form of one setpoint is the same steady state: the voltage and the ESC pulse, fed
    forward, settle to the setpoint's speed, which gives its thrust; at 0.5 m/s advance too."""
    from marine_sim.runtime.setpoints import setpoints_for_commands
    from marine_sim.actuators import inverse

    act = load_vehicle("bluerov2_heavy").actuators
    for va in (0.0, 0.5):
        sp = setpoints_for_commands(act, commands, mode, np.full(8, va))
        for i in range(8):
            n = sp.speed[i]
            assert inverse.force_for_speed(act, i, n, va) == pytest.approx(sp.thrust[i], abs=1e-9)
            for form, value in (("voltage", sp.voltage[i]), ("pwm", sp.pwm[i])):
                assert inverse.steady_speed(act, i, value, form, va) == \
                    pytest.approx(n, rel=1e-6, abs=1e-6), (mode, va, i, form)


class ReportingSink(SimSink):
    """Hardware that reports fixed propeller speeds [rev/s], fresh at every read (NaN: a
    value the sink withheld, as every sink does with one beyond plausible_report)."""

    def __init__(self, names, speeds):
        super().__init__(tuple(names))
        self.speeds = np.asarray(speeds, dtype=float)

    def read(self):
        r = ThrusterReport.empty(self.m)
        r.speed[:], r.age[:] = self.speeds, 0.0
        return r


def test_fresh_speed_reports_are_taken_and_withheld_ones_are_not():
    """The hull takes each fresh measured speed and its gap is kept; a thruster whose report
    is NaN (none, or withheld as implausible by the sink's one check) keeps its own motor
    state (a corrupt report through a real sink: test_backends_can)."""
    r = runner(duration=0.2, events={"odometry": 1, "sink": 1})
    r.sink = ReportingSink(r.act.thruster_names, [math.nan, 10.0, math.nan, 0.0])
    r.run()
    st = r.sim.state
    assert np.all(np.isfinite(st.nu)) and st.propeller_speed[1] == pytest.approx(10.0)
    assert math.isnan(r.speed_gap[0]) and math.isfinite(r.speed_gap[1])


def test_lockstep_gate_counts_only_the_reply_for_the_period():
    gate = LockstepGate(("a", "b"))
    gate.begin(20_000_000)
    gate.arrive("a")
    assert not gate.released
    gate.arrive("c")
    assert not gate.released
    gate.arrive("b")
    assert gate.released
    any_gate = LockstepGate(())
    any_gate.begin(40_000_000)
    any_gate.arrive("cmd_wrench", 20_000_000)     # stamped for an earlier period: no
    assert not any_gate.released
    any_gate.arrive("cmd_wrench", 40_000_000)
    assert any_gate.released


def test_runner_lockstep_advances_one_period_per_reply():
    r = runner(lockstep_every=5, lockstep_timeout=5.0, events={"odometry": 5})
    seen = []

    def controller(tick):
        seen.append(tick.t)
        if tick.repeat:
            return
        # reply from another thread, as a ROS callback would
        threading.Thread(target=r.submit_wrench, args=([1.0, 0, 0, 0, 0, 0], "wrench",
                                                       int(round(tick.t * 1e9)))).start()
        if tick.t >= 0.5 - 1e-9:
            r.stop()
    r.add_hook(controller)
    r.run()
    assert seen[0] == 0.0 and np.allclose(np.diff(seen), 0.05)
    assert r.lockstep_timeouts == 0


def test_every_shipped_submerged_vehicle_has_a_free_surface_and_starts_at_rest():
    for name in shipped_vehicles():
        veh = load_vehicle(name)
        if veh.hull.surface is None:
            assert veh.hull.height, name
        r = runner(name, duration=5.0)
        r.run()
        assert np.all(np.abs(r.sim.state.nu) < 0.05), (name, r.sim.state.nu)


def test_rest_depth_closed_forms():
    uris = load_vehicle("uris").hull      # W = B: 1 m below fully submerged
    assert rest_depth(uris, G, RHO) == pytest.approx(0.35 / 2 + 0.03 + 1.0)
    assert launch_depth(uris, G, RHO) == pytest.approx(0.35 / 2 + 0.03)   # held just awash
    rov = load_vehicle("bluerov2_heavy").hull     # positively buoyant: floats
    w, b = rov.weight_and_buoyancy(G, RHO)
    assert b > w
    z = rest_depth(rov, G, RHO)
    assert 0.5 + (z + rov.center_of_buoyancy[2]) / rov.height == pytest.approx(w / b)
    assert launch_depth(rov, G, RHO) == z
    assert rest_depth(load_vehicle("otter").hull, G, RHO) == 0.0
    assert launch_depth(load_vehicle("otter").hull, G, RHO) == 0.0


@pytest.mark.parametrize("vehicle", ["uris", "otter"])
def test_a_bad_wrench_is_refused_where_it_enters_counted_and_never_applied(vehicle):
    """Runner.submit_wrench refuses a bad wrench with the one check
    (allocation.check_wrench, which allocate() also makes for every other caller) and counts
    it; the good wrench's allocation is what is applied."""
    r = runner(vehicle, duration=0.1)
    assert r.submit_wrench([5.0, 0, 0, 0, 0, 1.0]) is None
    for bad in ([math.nan, 0, 0, 0, 0, 0], [0, 0, 2e6, 0, 0, 0]):
        problem = r.submit_wrench(bad)
        assert problem is not None and ("non-finite" in problem or "beyond" in problem)
    assert r.rejected == {"wrench": 2}
    r.run()
    # the good wrench's allocation is what was applied; the refused ones changed nothing
    assert np.any(r.applied_thrusters != 0.0) and np.all(np.isfinite(r.applied_thrusters))
    assert np.all(np.isfinite(r.sim.state.nu)) and r.sim.state.nu[0] > 0.0


def test_a_command_that_waited_in_a_queue_times_out_from_its_arrival():
    """``received``: a command that reached the process 0.2 s before its callback ran (a node
    behind real time) is stale on the wire 0.3 s after it arrived, i.e. 0.1 s after the
    callback; a ``received`` in the future is taken as now."""
    wall = [10.0]
    buf = CommandBuffer([0.0, 0.0], clock=lambda: wall[0])
    buf.set_all([5.0, 5.0], 1.0, received=9.8)
    assert buf.wall_deadline(0.3).tolist() == pytest.approx([10.1, 10.1])
    wall[0] = 10.11
    assert buf.wall_stale(0.3).all()
    buf.set_one(0, 4.0, 2.0, received=99.0)
    assert buf.wall[0] == 10.11


def test_received_at_reads_the_middlewares_receive_stamp():
    import time as _t

    from marine_sim.ros.subscriptions import received_at

    before = _t.monotonic()
    got = received_at({"received_timestamp": _t.time_ns() - 200_000_000})
    assert before - 0.2 - 0.05 <= got <= _t.monotonic() - 0.2 + 1e-3
    assert received_at({"received_timestamp": 0}) is None and received_at({}) is None
    assert received_at({"received_timestamp": _t.time_ns() + 10**9}) <= _t.monotonic()
