"""Two real ArduSub SITL instances (-I 0 and -I 1) fly two BlueROV2 Heavy of one world in
lockstep, beside a third vehicle on the world's clock.

Needs MARINE_SIM_ARDUSUB_SITL and/or MARINE_SIM_ARDUSUB47_SITL (see conftest.py: once per
binary); `make sitl-test`.
"""
import threading

import pytest

from sitl_tools import Gcs
from support.timing import wait_until

from marine_sim.autopilot.links import attach_world_links, port_for
from marine_sim.runtime.world import WorldConfig, WorldRunner
from marine_sim.vehicle.world import load_world

MANUAL = 19
FRAME = 1.0 / 1200                   # ArduSub SITL's SIM_RATE_HZ default


def wait(pred, timeout, what):
    assert wait_until(pred, timeout, step=0.05), f"timed out waiting for {what}"


def test_two_ardusub_instances_fly_one_world_in_lockstep(ardusub, gcs, tmp_path):
    world = load_world("ardusub_pair")
    wr = WorldRunner(world, WorldConfig(real_time_factor=0.0, seed=2))
    attach_world_links(wr)
    assert {n: link.address[1] for n, link in wr.links.items()} == \
        {"rov1": port_for("ardupilot", 0), "rov2": port_for("ardupilot", 1)} == \
        {"rov1": 9002, "rov2": 9012}
    errors = []

    def body():
        try:
            wr.run()
        except Exception as e:  # noqa: BLE001 - reported by the test
            errors.append(e)
    th = threading.Thread(target=body, daemon=True)
    th.start()
    try:
        ardusub(tmp_path / "sub0", speedup=5, name="ardusub0", instance=0)
        ardusub(tmp_path / "sub1", speedup=5, name="ardusub1", instance=1)
        stations = [gcs(lambda: Gcs("tcp:127.0.0.1:5760", rate=20.0)),
                    gcs(lambda: Gcs("tcp:127.0.0.1:5770", rate=20.0))]
        for s in stations:
            s.wait_heartbeat(60)
        wait(lambda: wr.t >= 4.0 or errors, 120, "4 s of world time")
        assert not errors, errors
        # rov2 alone: MANUAL, armed, diving; rov1 stays disarmed
        s2 = stations[1]
        s2.sticks(0, 0, 500, 0)
        ack = s2.command(176, 1, MANUAL)
        assert ack is not None and ack.result == 0, ack
        ack = s2.arm()
        assert ack is not None and ack.result == 0, ack
        s2.wait(s2.armed, 10, "rov2 armed")
        s2.sticks(0, 0, 200, 0)
        t0 = wr.t
        d0 = {n: wr.runners[n].sim.state_vector[2] for n in wr.runners}
        wait(lambda: wr.t >= t0 + 3.0 or errors, 120, "3 s more of world time")
        assert not errors, errors
        wr.set_paused(True)             # hold both autopilots while we read
        # the last replies go out before the world steps rov3 up to them: wait for that
        wait(lambda: wr.runners["rov3"].k == min(wr.runners[n].k for n in ("rov1", "rov2")),
             30, "rov3 on the linked vehicles' step count")                # one clock
        t1, t2 = (wr.links[n].plant.t for n in ("rov1", "rov2"))
        assert abs(t1 - t2) <= FRAME + 1e-9          # lockstep: at most one frame apart
        d = {n: wr.runners[n].sim.state_vector[2] for n in wr.runners}
        assert d["rov2"] - d0["rov2"] > 0.2                         # dove
        # rov1 (disarmed: neutral pulses) rises as the undriven rov3 does, from one depth
        assert abs(d["rov1"] - d["rov3"]) < 0.01 and d["rov2"] - d["rov1"] > 0.3
        for n in ("rov1", "rov2"):
            st = wr.links[n].status
            assert st.frames > 1000 and st.bad_packets == 0 and st.restarts == 0
        print(f"\nworld: t {wr.t:.3f} s, rov1 {t1:.4f} s / rov2 {t2:.4f} s, frames "
              f"{wr.links['rov1'].status.frames} / {wr.links['rov2'].status.frames}, depth "
              f"rov1 {d['rov1']:.3f} rov2 {d['rov2']:.3f} rov3 {d['rov3']:.3f} m")
    finally:
        wr.stop()
        th.join(5.0)
        wr.close()
