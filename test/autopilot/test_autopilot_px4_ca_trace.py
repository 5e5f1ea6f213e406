"""The real PX4 of the control-allocation line driving the BlueROV2 Heavy, replayed.

The trace (test/data/traces/px4_ca_heavy_manual.jsonl.gz)
(described in docs/autopilots.md) is every HIL_ACTUATOR_CONTROLS a PX4 SITL built from UoA-DTRG/PX4-Autopilot c7a09d8ac6
(`git describe` v1.13.0-alpha1-6821, main of 2024-07), airframe
1022_gazebo-classic_uuv_bluerov2_heavy at its defaults, sent to our link with the shipped
bluerov2_heavy.yaml map, in MANUAL: armed with neutral sticks, throttle +0.5, yaw right.
Its answers are replayed here in order, one per HIL_SENSOR of a fresh link.

What the binary showed and these tests hold: no fill values in this line (outputs without a
function read 0, not -1 / -3; disarmed all 0); armed neutral all eight outputs exactly 0;
throttle allocates outputs 0..3 equal and positive (every horizontal rotor axis has +x),
verticals 0; yaw allocates 0 and 3 against 1 and 2.  Through the map: neutral leaves the
Heavy undriven, the surge phase moves it north, the yaw phase turns it to starboard.
"""
import gzip
import json
from pathlib import Path

import numpy as np
import pytest

from peers.px4_peer import Px4Peer
from support.timing import slack

from marine_sim.autopilot import PlantConfig, SimPlant, load_channel_map

TRACE = Path(__file__).resolve().parents[1] / "data" / "traces" / "px4_ca_heavy_manual.jsonl.gz"
START = (0.0, 0.0, 3.0)


def recorded():
    """[(phase, controls[16], mode)] of every answer PX4 sent, in order."""
    with gzip.open(TRACE, "rt") as f:
        rows = [json.loads(line) for line in f]
    return [(r["phase"], r["msg"]["controls"], r["msg"]["mode"]) for r in rows
            if r.get("dir") == "px4>sim"]


@pytest.fixture(scope="module")
def answers():
    return recorded()


@pytest.fixture(scope="module")
def heavy():
    from marine_sim.vehicle.file import load_vehicle
    return load_vehicle("bluerov2_heavy")


def replay(link, answers, on_frame=None):
    """The recorded answers in order, from the first HIL_SENSOR on (the link waits for it:
    no unanswered boot frame, so answer k is the (k+1)-th physics step);
    ``on_frame(k, phase)`` once answer k has been applied and stepped."""
    # the first step may wait for the physics kernels to compile on a loaded machine: far
    # longer than the peer's quiet-machine socket timeout
    peer = Px4Peer(link.address, boot_frames=0, mav_type=12, timeout=slack(30.0))
    s = peer.next_sensor()
    for k, (phase, controls, mode) in enumerate(answers):
        peer.answer(s, armed=bool(mode & 128), controls=controls)
        s = peer.next_sensor()             # sent after the step: the state is answer k's
        if on_frame is not None:
            on_frame(k, phase)
    return peer


def armed_in(answers, phase):
    return np.array([c for p, c, m in answers if p == phase and m & 128])


def test_trace_shows_no_fills_and_the_ca_allocation(answers):
    """The recording itself (what the binary sent)."""
    disarmed = [c for _p, c, m in answers if not m & 128]
    assert len(disarmed) > 500 and all(v == 0.0 for c in disarmed for v in c)
    every = np.array([c for _p, c, _m in answers])
    assert np.all(every[:, 8:] == 0.0)                   # no function: 0, never -1 / -3
    neutral = armed_in(answers, "neutral")
    assert len(neutral) > 500 and np.all(neutral == 0.0)
    surge = armed_in(answers, "surge")[-100:]
    assert np.all(surge[:, :4] > 0.05) and np.ptp(surge[:, :4], axis=1).max() < 1e-3
    vert = surge[:, 4:8]      # CA_ROTOR4..7 axes z -1, +1, +1, -1; 4, 5 forward of 6, 7
    assert np.abs(-vert[:, 0] + vert[:, 1] + vert[:, 2] - vert[:, 3]).max() < 0.01  # no heave
    assert np.all(-vert[:, 0] + vert[:, 1] > 0.05)   # front pair pushes down: nose-down moment
    yaw = armed_in(answers, "yaw")[-100:]
    assert np.all(yaw[:, 0] < 0) and np.all(yaw[:, 2] < 0)     # yaw moment of rotors 0, 2
    assert np.all(yaw[:, 1] > 0) and np.all(yaw[:, 3] > 0)     # (px Fy - py Fx) is -0.8
    assert np.abs(yaw[:, 4:8]).max() < 1e-3


@pytest.fixture(scope="module")
def flown(heavy, answers):
    """The whole trace replayed into the Heavy with the shipped map: the link and, per
    answer, (phase, N, E, D, yaw) after it."""
    import threading
    from marine_sim.autopilot.px4_hil import Px4HilLink
    plant = SimPlant(heavy, seed=3, config=PlantConfig(start_position=START))
    link = Px4HilLink(plant, load_channel_map("bluerov2_heavy", "px4", heavy), port=0,
                      boot_wait=5.0)
    stop = threading.Event()
    th = threading.Thread(target=link.serve, kwargs=dict(should_stop=stop.is_set), daemon=True)
    th.start()
    path = []
    try:
        peer = replay(link, answers, on_frame=lambda k, phase: path.append(
            (phase, *link.plant.sim.state_vector[:3], link.plant.euler()[2])))
        peer.close()
    finally:
        stop.set()
        th.join(3)
        link.close()
    return link, path


def test_replayed_neutral_leaves_the_heavy_undriven(heavy, flown):
    """Up to the end of the armed neutral phase the Heavy moves exactly as an undriven twin
    (the buoyant vehicle rising), and the guard saw no fill, range or map problem."""
    link, path = flown
    st = link.status
    assert not st.mismatch and st.refused_frames == 0 and st.fill_values == 0
    assert st.out_of_range == 0 and st.bad_packets == 0 and st.stale_answers == 0
    last = max(k for k, p in enumerate(path) if p[0] == "neutral")
    twin = SimPlant(heavy, seed=3, config=PlantConfig(start_position=START))
    assert st.unanswered == 0
    for _ in range(last + 1):
        twin.step(link.dt, [0.0] * twin.n_thrusters, "normalized")
    assert np.abs(np.subtract(path[last][1:4], twin.sim.state_vector[:3])).max() < 1e-9


def test_replayed_surge_goes_north_and_yaw_to_starboard(flown):
    _link, path = flown

    def change(phase):
        ks = [k for k, p in enumerate(path) if p[0] == phase]
        a, b = path[ks[0] - 1], path[ks[-1]]
        return np.subtract(b[1:], a[1:])
    surge, yaw = change("surge"), change("yaw")
    assert surge[0] > 0.01 and abs(surge[1]) < 0.3 * surge[0]         # north
    yaw_turn = (yaw[3] + np.pi) % (2 * np.pi) - np.pi
    assert yaw_turn > np.radians(5.0)                                  # nose to starboard
