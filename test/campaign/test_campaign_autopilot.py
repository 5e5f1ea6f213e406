"""The ArduSub-in-the-loop campaign scenario without the real binary: spec validation, the
autopilot-parameter draws, instance slots and their ports, the metrics against closed forms,
the one-line error of a worker without the binary, and failure rows from a SITL process that
dies or stalls (real processes: a program that exits at once, one that listens on SITL's
MAVLink port and never sends a frame). The flights themselves run in test/sitl."""
from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from marine_sim.autopilot.links import ardupilot_ports, port_for
from marine_sim.autopilot.sitl import BINARY_VAR, InstanceSlot, SitlUnavailable, ardusub_binary
from marine_sim.campaign import autopilot
from marine_sim.campaign.sample import build, draw
from marine_sim.campaign.spec import SpecError, parse_spec

RAW = {"vehicle": "bluerov2_heavy", "samples": 4, "seed": 2,
       "parameters": {"hydrostatics.displaced_volume": {"dist": "uniform", "low": 0.01206,
                                                        "high": 0.01474}},
       "environment": {"current": [{"dist": "uniform", "low": 0.0, "high": 0.3}, 0, 0]},
       "scenario": {"type": "ardusub_alt_hold", "depth": 5.0, "step": 1.0,
                    "parameters": {"PSC_POSZ_P": {"dist": "uniform", "low": 2.0, "high": 4.0},
                                   "ATC_ANG_YAW_P": 4.5}}}


def spec_of(**over):
    raw = {**RAW, **over}
    return parse_spec(raw, "ap.yaml")


def scenario_of(**over):
    return spec_of(scenario={**RAW["scenario"], **over})


def test_the_spec_draws_the_autopilot_parameters_beside_vehicle_and_current():
    spec = spec_of()
    names = [d.name for d in spec.draws]
    assert names == ["hydrostatics.displaced_volume", "env.current[0]", "env.current[1]",
                     "env.current[2]", "ap.PSC_POSZ_P", "ap.ATC_ANG_YAW_P"]
    assert spec.metrics == autopilot.SCENARIOS["ardusub_alt_hold"][1]
    assert spec.scenario["arm_time"] == 45.0 and spec.scenario["speedup"] == 100.0
    for i in range(spec.total):
        v = draw(spec, i)
        assert 2.0 <= v["ap.PSC_POSZ_P"] <= 4.0 and v["ap.ATC_ANG_YAW_P"] == 4.5
        assert 0.01206 <= v["hydrostatics.displaced_volume"] <= 0.01474
        assert 0.0 <= v["env.current[0]"] <= 0.3
        vehicle, env, _ = build(spec, v, 0)        # ap.* never reaches the vehicle file
        assert vehicle.hull.displaced_volume == pytest.approx(v["hydrostatics.displaced_volume"])
        assert env.current_ned[0] == v["env.current[0]"]
    assert draw(spec, 3) == draw(spec_of(samples=9), 3)      # a function of (seed, index)


def test_every_sample_is_launched_at_the_surface_where_ardusub_zeroes_its_depth():
    """A light draw floats at its equilibrium (submerged fraction 1/2 + z_cb/height = W/B), a
    heavy one is held with its hull just fully submerged (z_cb = height/2), not 1 m deeper
    where a free simulation rests it: ArduSub zeroes its depth where it boots. A spec's own
    initial z is kept."""
    g, rho = 9.80665, 1025.0
    for volume in (0.01206, 0.01474):                  # 10 % heavy, 10 % light
        spec = spec_of(parameters={"hydrostatics.displaced_volume": volume},
                       environment={"water_density": rho})
        values = draw(spec, 0)
        hull = build(spec, values, 0)[0].hull
        w, b = hull.weight_and_buoyancy(g, rho)
        z_b, h = float(hull.center_of_buoyancy[2]), hull.height
        z = autopilot._runner(spec, values, 0).start_pose[0][2]
        if b > w:
            assert 0.5 + (z + z_b) / h == pytest.approx(w / b)
        else:
            assert volume == 0.01206 and z == pytest.approx(0.5 * h - z_b)
    spec = spec_of(initial={"z": 2.5})
    assert autopilot._runner(spec, draw(spec, 0), 0).start_pose[0][2] == 2.5


@pytest.mark.parametrize("over, key", [
    ({"depht": 5.0}, "scenario.depht"),
    ({"step": 0}, "scenario.step"),
    ({"depth": 1.0, "step": -2.0}, "scenario.step"),
    ({"speedup": -1}, "scenario.speedup"),
    ({"arm_time": 0.5}, "scenario.arm_time"),
    ({"timeout": "long"}, "scenario.timeout"),
    ({"parameters": {"psc_posz_p": 1.0}}, "scenario.parameters.psc_posz_p"),
    ({"parameters": {"PSC_POSZ_P": {"dist": "uniform", "low": 3, "high": 2}}},
     "scenario.parameters.PSC_POSZ_P.high"),
])
def test_a_bad_scenario_key_is_named(over, key):
    with pytest.raises(SpecError) as err:
        scenario_of(**over)
    assert f"`{key}`" in str(err.value) or key in str(err.value)
    assert "\n" not in str(err.value)


def test_an_unknown_metric_and_a_vehicle_without_an_ardupilot_map_are_named():
    with pytest.raises(SpecError, match=r"metrics\[0\].*hold_depth_error"):
        spec_of(metrics=["hold_depth_eror"])
    with pytest.raises(SpecError, match="vehicle.*ArduPilot channel map"):
        spec_of(vehicle="uris", parameters={})
    with pytest.raises(SpecError, match="ardusub_alt_hold"):      # listed among the types
        spec_of(scenario={"type": "ardusub_althold"})


def test_the_port_table_is_port_for_and_sitl_cmdline_moved_by_ten_per_instance():
    for n in (0, 1, 7):
        ports = ardupilot_ports(n)
        assert ports["json"] == ("udp", port_for("ardupilot", n)) == ("udp", 9002 + 10 * n)
        assert ports["mavlink"] == ("tcp", 5760 + 10 * n)
    sets = [{p for _, p in ardupilot_ports(n).values()} for n in range(64)]
    assert all(not (a & b) for i, a in enumerate(sets) for b in sets[i + 1:])
    with pytest.raises(ValueError):
        ardupilot_ports(-1)


HOLDER = textwrap.dedent("""
    import sys, time
    from marine_sim.autopilot.sitl import InstanceSlot
    slot = InstanceSlot.claim(folder=sys.argv[1])
    print(slot.instance, flush=True)
    time.sleep(60)
""")


def test_two_processes_claim_two_slots_and_a_killed_holder_frees_its_own(tmp_path):
    procs = [subprocess.Popen([sys.executable, "-c", HOLDER, str(tmp_path)],
                              stdout=subprocess.PIPE, text=True) for _ in range(2)]
    try:
        got = sorted(int(p.stdout.readline()) for p in procs)
        assert len(set(got)) == 2
        mine = InstanceSlot.claim(folder=tmp_path)
        assert mine.instance not in got
        mine.release()
        os.kill(procs[0].pid, signal.SIGKILL)
        procs[0].wait(10)
        again = InstanceSlot.claim(folder=tmp_path)      # the kernel dropped its lock
        assert again.instance in got
        again.release()
    finally:
        for p in procs:
            p.kill()
            p.wait()


def test_a_slot_whose_port_another_program_holds_is_skipped(tmp_path):
    import socket

    first = InstanceSlot.claim(folder=tmp_path)
    n = first.instance
    first.release()
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", ardupilot_ports(n)["json"][1]))
        slot = InstanceSlot.claim(first=n, folder=tmp_path)
        assert slot.instance > n
        slot.release()


def test_without_the_binary_the_error_is_one_line_naming_the_variable(monkeypatch):
    monkeypatch.delenv(BINARY_VAR, raising=False)
    with pytest.raises(SitlUnavailable) as err:
        ardusub_binary()
    assert BINARY_VAR in str(err.value) and "\n" not in str(err.value)
    with pytest.raises(SitlUnavailable):
        autopilot.run_sample(spec_of(), 0)
    monkeypatch.setenv(BINARY_VAR, "/nonexistent/ardusub")
    with pytest.raises(SitlUnavailable, match="not an executable"):
        ardusub_binary()


def test_a_worker_without_the_binary_fails_the_campaign_in_one_line(monkeypatch):
    pytest.importorskip("distributed")
    from marine_sim.campaign.execute import run_campaign

    monkeypatch.delenv(BINARY_VAR, raising=False)          # the LocalCluster's workers inherit it
    with pytest.raises(SitlUnavailable) as err:
        run_campaign(spec_of(samples=2), workers=1, progress=False)
    assert BINARY_VAR in str(err.value) and "\n" not in str(err.value)


def test_metrics_of_a_first_order_depth_response_match_its_closed_form():
    """Depth z = target + step (1 - exp(-(t - t_s) / tau)) after the step, the target before;
    heading a constant offset: rise time tau ln 9, settling time tau ln(1 / band) (to 1e-4
    relative: the final level is the last window's mean), no overshoot, the offsets back."""
    sc = dict(autopilot.SCENARIOS["ardusub_alt_hold"][0], hold_window=10.0, band=0.1)
    tau, t_hold, t_step, target, step = 2.0, 45.0, 80.0, 5.2, 1.0
    t = np.round(np.arange(0, 110 + 1e-9, 0.001), 9)
    z = np.where(t < t_step, target, target + step * (1 - np.exp(-(t - t_step) / tau)))
    psi = np.where(t < t_hold, 0.0, 1.0 + math.radians(2.0))
    m = autopilot.metrics(np.column_stack([t, z, psi]), sc, t_hold, 1.0, target, t_step,
                          target + step)
    assert m["hold_depth_error"] == pytest.approx(0.0, abs=1e-12)
    assert m["hold_depth_sigma"] == pytest.approx(0.0, abs=1e-12)
    assert m["heading_error_max"] == pytest.approx(2.0, abs=1e-9)
    assert m["heading_error_rms"] == pytest.approx(2.0, abs=1e-9)
    assert m["step_rise_time"] == pytest.approx(tau * math.log(9), abs=3e-3)
    assert m["step_settling_time"] == pytest.approx(tau * math.log(10), abs=3e-3)
    # none beyond the final level but the tail's own last 1e-5 m (the level is its mean)
    assert m["step_overshoot"] == pytest.approx(0.0, abs=1e-4)
    expect = -step * np.mean(np.exp(-(t[t >= 100.0 + 1e-9] - t_step) / tau))
    assert m["step_depth_error"] == pytest.approx(expect, rel=1e-9)


def fake_sitl(tmp_path, body: str) -> str:
    """A real executable standing in for a SITL that misbehaves."""
    path = tmp_path / "fake_ardusub"
    path.write_text(f"#!{sys.executable}\n" + textwrap.dedent(body))
    path.chmod(0o755)
    return str(path)


def test_a_sitl_that_dies_gives_a_failure_row_and_the_campaign_goes_on(tmp_path, monkeypatch):
    monkeypatch.setenv(BINARY_VAR, fake_sitl(tmp_path, "import sys; sys.exit(3)\n"))
    monkeypatch.delenv("MARINE_SIM_ARDUSUB_DEFAULTS", raising=False)
    monkeypatch.setenv("MARINE_SIM_SITL_LOCK_DIR", str(tmp_path / "locks"))
    monkeypatch.setattr(autopilot, "_SLOT", None)
    from marine_sim.campaign.execute import run_local
    from marine_sim.campaign.results import read_rows, summary, write_rows

    spec = spec_of(samples=2)
    rows = run_local(spec)                     # the campaign's path: batched.run_chunk
    assert [r["sample"] for r in rows] == [0, 1]
    for r in rows:
        assert r["error"].startswith("SitlDied: ") and "code 3" in r["error"], r["error"]
        assert math.isnan(r["hold_depth_error"]) and r["wall_s"] > 0
        assert r["ap.ATC_ANG_YAW_P"] == 4.5    # the draws are in the row all the same
    write_rows(tmp_path / "out", spec, rows)   # the results dataset takes the failure rows
    back = read_rows(tmp_path / "out", spec)
    assert [(r["sample"], r["error"], r["ap.PSC_POSZ_P"]) for r in back] == \
        [(r["sample"], r["error"], r["ap.PSC_POSZ_P"]) for r in rows]
    assert summary(spec, tmp_path / "out")[""]["failed"] == 2


STALL = """
import socket, sys, time
n = int([a for a in sys.argv if a.startswith("-I")][0][2:])
s = socket.socket()
s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
s.bind(("127.0.0.1", 5760 + 10 * n))
s.listen(1)
open("pid", "w").write(str(__import__("os").getpid()))
c, _ = s.accept()
time.sleep(600)          # never a servo frame
"""


def test_a_stalled_sitl_times_out_into_a_row_and_is_killed(tmp_path, monkeypatch):
    monkeypatch.setenv(BINARY_VAR, fake_sitl(tmp_path, STALL))
    monkeypatch.delenv("MARINE_SIM_ARDUSUB_DEFAULTS", raising=False)
    monkeypatch.setenv("MARINE_SIM_SITL_LOCK_DIR", str(tmp_path / "locks"))
    monkeypatch.setattr(autopilot, "_SLOT", None)
    spec = scenario_of(stall_timeout=1.5)
    seen = []
    from marine_sim.autopilot import sitl

    class Watched(sitl.ArduSubProcess):
        def __init__(self, *a, **k):
            super().__init__(*a, **k)
            seen.append(self)
    monkeypatch.setattr(sitl, "ArduSubProcess", Watched)
    t0 = time.monotonic()
    row = autopilot.run_sample(spec, 0)
    assert row["error"].startswith("SitlTimeout: no frame from ardusub for 1.5 s"), row["error"]
    assert time.monotonic() - t0 < 60
    assert len(seen) == 1 and not seen[0].alive()          # killed at the end of the sample
    with pytest.raises(ProcessLookupError):
        os.killpg(seen[0].pid, 0)


def test_a_draw_that_makes_no_valid_vehicle_is_a_row_not_a_stopped_campaign(tmp_path,
                                                                            monkeypatch):
    monkeypatch.setenv(BINARY_VAR, fake_sitl(tmp_path, "import sys; sys.exit(3)\n"))
    monkeypatch.delenv("MARINE_SIM_ARDUSUB_DEFAULTS", raising=False)
    monkeypatch.setenv("MARINE_SIM_SITL_LOCK_DIR", str(tmp_path / "locks"))
    monkeypatch.setattr(autopilot, "_SLOT", None)
    spec = spec_of(parameters={"hydrostatics.displaced_volume": -0.01})
    row = autopilot.run_sample(spec, 0)
    assert row["error"].startswith("VehicleFileError: ") and "displaced_volume" in row["error"]
    assert math.isnan(row["step_depth_error"])
