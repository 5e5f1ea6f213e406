"""What PX4's outputs may drive (marine_sim/autopilot/px4_outputs.py): the real PX4 v1.11
trace replayed into the link (boot: nothing moves; fill values: no thrust), a map that does
not fit the airframe refused, the HippoCampus map's signs, HIL_STATE_QUATERNION at PX4's
interval.

The trace (test/data/traces/px4_uuv_boot_arm_manual.jsonl.gz, described in
test/data/traces/README.md) was recorded from PX4 v1.11 (HippoCampus fork,
airframe 1021_uuv_hippocampus): its HIL_ACTUATOR_CONTROLS are answered here in the recorded
order, one per HIL_SENSOR of our link.
"""
import gzip
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from peers.px4_peer import Px4Peer  # noqa: E402
from support.timing import slack  # noqa: E402

from marine_sim.autopilot import PlantConfig, SimPlant, load_channel_map  # noqa: E402
from marine_sim.core.dynamics import X_NU  # noqa: E402
from marine_sim.errors import ChannelMapError  # noqa: E402
from marine_sim.vehicle.file import load_vehicle  # noqa: E402

TRACE = Path(__file__).resolve().parents[1] / "data" / "traces" / "px4_uuv_boot_arm_manual.jsonl.gz"


def nu(link):
    """Body velocity (u, v, w, p, q, r) [m/s, rad/s] of the link's vehicle."""
    return link.plant.sim.state_vector[X_NU]


def recorded_answers():
    """[(controls[16], mode)] of every HIL_ACTUATOR_CONTROLS PX4 sent, in order."""
    out = []
    with gzip.open(TRACE, "rt") as f:
        for line in f:
            rec = json.loads(line)
            msg = rec.get("msg", {})
            if rec.get("dir") == "px4>sim" and msg.get("mavpackettype") == "HIL_ACTUATOR_CONTROLS":
                out.append((msg["controls"], msg["mode"]))
    return out


@pytest.fixture(scope="module")
def answers():
    return recorded_answers()


@pytest.fixture
def serving(px4_serving):
    def make(vehicle_name, map_name=None, start=(0.0, 0.0, 2.0), **kw):
        vehicle = load_vehicle(vehicle_name)
        plant = SimPlant(vehicle, seed=3, config=PlantConfig(start_position=start))
        cmap = load_channel_map(map_name or vehicle_name, "px4", vehicle)
        kw.setdefault("boot_wait", 0.001)     # replay's 50 unanswered boot frames: fast
        return px4_serving(plant, cmap, **kw)
    return make


def replay(link, answers, start=0, stop=None, on_frame=None):
    """Boot (50 unanswered frames, as PX4 does), then answer with the recorded controls."""
    # a loaded machine's first frames (the kernels warming up) may take longer than the peer's
    # quiet-machine 2 s socket timeout
    peer = Px4Peer(link.address, boot_frames=50, timeout=slack(2.0))
    for _ in range(50):
        peer.frame()
    for k, (controls, mode) in enumerate(answers[start:stop]):
        s = peer.next_sensor()
        peer.answer(s, armed=bool(mode & 128), controls=controls)
        if on_frame is not None:
            on_frame(k, controls, mode)
    peer.next_sensor()           # the last answer has been applied and stepped
    return peer


def test_trace_has_the_fill_values_the_link_must_ignore(answers):
    """The recording itself: disarmed all 0; armed index 4 = -1 and 5..15 = -3."""
    armed = [c for c, m in answers if m & 128]
    disarmed = [c for c, m in answers if not m & 128]
    assert len(armed) > 3000 and len(disarmed) > 500
    assert all(v == 0.0 for c in disarmed for v in c)
    assert all(c[4] == -1.0 and set(c[5:]) == {-3.0} for c in armed)
    assert {tuple(c[:4]) for c in armed} >= {(-1.2,) * 4, (0.0,) * 4, (0.2, -0.2, -0.2, 0.2)}


def test_replayed_px4_on_the_hippocampus_boot_and_fills_do_not_move_it(serving, answers):
    """Boot and the disarmed part of the trace: no thrust, so the neutrally buoyant
    HippoCampus stays where it started; armed neutral with the fills: still no thrust."""
    link = serving("hippocampus")
    first_armed = next(k for k, (_c, m) in enumerate(answers) if m & 128)
    neutral_end = first_armed + 400            # 1.6 s armed at neutral sticks
    assert all(c[:4] == [0.0] * 4 for c, _m in answers[first_armed + 14:neutral_end])
    peer = replay(link, answers, stop=neutral_end)
    st = link.status
    assert st.unanswered == 50 and st.stale_answers == 0 and st.bad_packets == 0
    assert not st.mismatch and st.refused_frames == 0
    assert st.out_of_range == 4 * 14           # the -1.2 of the first 14 armed frames
    assert st.fill_values == 0                 # index 4 is not mapped on the HippoCampus
    pos = link.plant.state.position
    assert np.abs(pos - [0.0, 0.0, 2.0]).max() < 0.01
    assert np.abs(nu(link)).max() < 1e-3     # at rest
    peer.close()


def test_replayed_px4_on_the_hippocampus_thrust_stick_drives_forward(serving, answers):
    """The trace's thrust phase (z = 500, then 1000: 0.2 and 0.4 on all four) pushes the
    HippoCampus forward at the closed-form speed of 4 thrusters at 0.4 n_max against linear
    surge damping, u = 4 k (0.4 n_max)^2 / X_u (2 s = 4 time constants (m + X_udot) / X_u:
    within 3 %); yaw right (0.2, -0.2, -0.2, 0.2) turns it to starboard."""
    link = serving("hippocampus")
    thrust = [k for k, (c, m) in enumerate(answers) if m & 128 and c[:4] == [0.4] * 4]
    yaw = [k for k, (c, m) in enumerate(answers) if m & 128 and c[:4] == [0.2, -0.2, -0.2, 0.2]]
    speeds = {}
    peer = replay(link, answers, stop=thrust[-1] + 1)
    speeds["thrust"] = nu(link)[0]
    k, n_max, x_u = 4.41e-5, 175.0, 5.39                 # config/hippocampus.yaml
    assert speeds["thrust"] == pytest.approx(4 * k * (0.4 * n_max) ** 2 / x_u, rel=0.03)
    assert not link.status.mismatch
    peer.close()
    link2 = serving("hippocampus")
    peer = replay(link2, answers, stop=yaw[-1] + 1)
    r = nu(link2)[5]
    assert r > 0.05                                       # nose to starboard
    peer.close()


def test_replayed_px4_with_the_bluerov2_map_is_refused_and_never_dives(serving, answers):
    """The issue's accident: the >= 1.14 BlueROV2 map (t5..t8 on indices 4..7) against this
    v1.11 HippoCampus PX4. Indices 5..7 read -3 (0 us: not driven) from the first armed frame:
    the link refuses the map on that frame and says why; the vehicle does not dive."""
    link = serving("bluerov2_heavy", start=(0.0, 0.0, 2.0))
    first_armed = next(k for k, (_c, m) in enumerate(answers) if m & 128)
    depths = []
    peer = replay(link, answers, stop=first_armed + 1500,
                  on_frame=lambda k, c, m: depths.append(link.plant.sim.state_vector[2]))
    st = link.status
    assert "mapped outputs [5, 6, 7] read PX4's value for an output its airframe does not " \
        "drive" in st.mismatch and "1022_gazebo-classic_uuv_bluerov2_heavy" in st.mismatch
    assert st.fill_values == 3 * 1500 and st.out_of_range > 0
    assert st.refused_frames == 1500            # every armed frame, the first one included
    assert max(depths) < 2.05                 # buoyant BlueROV2: it rises, never dives
    peer.close()


def test_full_reverse_on_a_driven_output_is_thrust_from_arming_on(serving):
    """Arming in MANUAL with full sticks saturates output 0 at exactly -1.0 from the first
    armed frame and holds it (here 1.2 s, longer than the 1 s after which the link used to
    refuse the correct map): -1.0 at an index other than 4 is a driven output at its lowest
    pulse, so t1 gets full reverse thrust, nothing is counted as a fill, the map stands."""
    # the peer answers from the first frame: a long boot wait so that a loaded machine's late
    # first answer is not taken for PX4's unanswered boot
    link = serving("hippocampus", start=(0.0, 0.0, 3.0), boot_wait=1.0)
    peer = Px4Peer(link.address, boot_frames=0)
    for _ in range(300):
        peer.frame(outputs=[-1.0, 0.0, 0.0, 0.0])
    peer.next_sensor()                        # the 300th answer has been applied
    st = link.status
    assert st.fill_values == 0 and st.refused_frames == 0 and not st.mismatch
    assert nu(link)[0] < -0.02                # t1 (on the centre line's side) pushes it back
    assert abs(nu(link)[5]) > 1e-3            # off-centre thrust: it yaws as PX4 asked
    peer.close()


def test_a_mapped_output_that_px4_does_not_drive_refuses_the_map(serving):
    """Index 3 at -3 (0 us: an airframe with three outputs): refused on the first armed frame,
    every thruster neutral from then on (the three driven too), until PX4 reconnects."""
    link = serving("hippocampus", start=(0.0, 0.0, 3.0), boot_wait=1.0)
    peer = Px4Peer(link.address, boot_frames=0, driven=3)
    for _ in range(100):
        peer.frame(outputs=[0.5, 0.5, 0.5])
    peer.next_sensor()
    st = link.status
    assert "mapped outputs [3]" in st.mismatch and "hippocampus" in st.mismatch
    assert st.refused_frames == 100 and st.fill_values == 100
    assert abs(nu(link)[0]) < 1e-3            # never driven
    peer.close()
    peer = Px4Peer(link.address, boot_frames=0)               # PX4 restarted: checked anew
    for _ in range(50):
        peer.frame(outputs=[0.5, 0.5, 0.5, 0.5])
    assert not link.status.mismatch and nu(link)[0] > 0.05
    peer.close()


def test_minus_one_at_the_throttle_slot_is_thrust_under_a_map_for_px4_1_14(serving):
    """The throttle slot's 0 us value (-1 at index 4) is PX4 <= 1.13's; under the >= 1.14
    BlueROV2 map, with all eight outputs driven, -1 at index 4 is t5 at full reverse."""
    from marine_sim.autopilot.px4_outputs import mixer_era

    assert mixer_era("1.11 (mixer era <= 1.13)") and mixer_era("1.13") and mixer_era("?")
    assert not mixer_era(">=1.14") and not mixer_era("1.15")
    link = serving("bluerov2_heavy", start=(0.0, 0.0, 3.0), boot_wait=1.0)
    peer = Px4Peer(link.address, boot_frames=0, driven=8)
    for _ in range(200):
        peer.frame(outputs=[0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0])
    peer.next_sensor()
    st = link.status
    assert not st.mismatch and st.fill_values == 0 and st.refused_frames == 0
    assert np.abs(nu(link)).max() > 1e-3          # t5 thrusts: the vehicle moves
    peer.close()


def test_heartbeat_of_another_vehicle_type_refuses_the_map(serving):
    """The map says MAV_TYPE 12 (submarine); a PX4 reporting 2 (quadrotor) is refused."""
    link = serving("hippocampus", start=(0.0, 0.0, 3.0))
    peer = Px4Peer(link.address, boot_frames=0, mav_type=2)
    for _ in range(50):
        peer.frame(outputs=[0.5, 0.5, 0.5, 0.5])
    assert "MAV_TYPE 2" in link.status.mismatch
    assert abs(nu(link)[0]) < 1e-3
    peer.close()


@pytest.mark.parametrize("outputs, axis", [
    ([0.4, 0.4, 0.4, 0.4], 0),           # thrust -> u > 0
    ([-0.4, 0.4, -0.4, 0.4], 3),         # uuv_x roll + -> p > 0
    ([-0.4, -0.4, 0.4, 0.4], 4),         # pitch + (nose up) -> q > 0
    ([0.4, -0.4, -0.4, 0.4], 5),         # yaw + (to starboard) -> r > 0
])
def test_hippocampus_map_follows_the_uuv_x_mixer_signs(serving, outputs, axis):
    """PX4's uuv_x columns (docs/sources.md) move the HippoCampus along the positive FRD
    axis they command (nu = u v w p q r)."""
    link = serving("hippocampus", start=(0.0, 0.0, 3.0))
    peer = Px4Peer(link.address, boot_frames=0)
    for _ in range(50):
        peer.frame(outputs=outputs)
    v = nu(link)
    assert v[axis] > 0
    assert abs(v[axis]) == pytest.approx(np.abs(v).max())   # the commanded axis leads
    peer.close()


def test_hil_state_quaternion_at_the_interval_px4_asks_for(serving):
    """PX4 asks for HIL_STATE_QUATERNION every 5000 us; frames are 4000 us: 4 per 5 frames."""
    link = serving("hippocampus")
    peer = Px4Peer(link.address, boot_frames=0)
    for _ in range(500):
        peer.frame()
    gt = [m.time_usec for m in peer.other if m.get_type() == "HIL_STATE_QUATERNION"]
    assert abs(len(gt) - 400) <= 3            # (the request arrives after the first frame)
    assert np.mean(np.diff(gt)) == pytest.approx(5000, rel=0.01)
    peer.close()


def test_vehicle_without_a_px4_map_gets_a_clear_error():
    """uris has no PX4 map: the message says so, lists the shipped ones and the fix."""
    with pytest.raises(ChannelMapError) as err:
        load_channel_map("uris", "px4", load_vehicle("uris"))
    text = str(err.value)
    assert "no px4 channel map for vehicle `uris`" in text
    assert "hippocampus" in text and "--map" in text and "autopilot_map" in text


def test_map_must_declare_airframe_and_version():
    vehicle = load_vehicle("hippocampus")
    from marine_sim.autopilot.channel_map import parse_channel_map
    thr = {f"t{i}": {"control": i - 1} for i in range(1, 5)}
    with pytest.raises(ChannelMapError, match="px4_version"):
        parse_channel_map({"vehicle": "hippocampus", "px4": {"airframe": "x",
                                                              "thrusters": thr}},
                          "m.yaml", "px4", vehicle)
    bad = dict(thr, t1={"control": 0, "range": [1, 0]})
    with pytest.raises(ChannelMapError, match=r"px4.thrusters.t1.range"):
        parse_channel_map({"vehicle": "hippocampus", "px4": {"airframe": "x", "px4_version": "1",
                                                              "thrusters": bad}},
                          "m.yaml", "px4", vehicle)


def _free_tcp_port():
    import socket
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def test_cli_flies_the_hippocampus_with_px4_and_names_its_map(answers):
    """`marine-sim hil hippocampus --autopilot px4`: the shipped uuv_x map (stated in the
    first line), PX4's recorded boot and arming answered, no refusal, ends at --duration."""
    import subprocess
    port = _free_tcp_port()
    proc = subprocess.Popen([sys.executable, "-m", "marine_sim.cli.main", "hil", "hippocampus",
                             "--autopilot", "px4", "--port", str(port), "--duration", "2"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        first = proc.stdout.readline()
        assert "hippocampus_uuv_x.yaml" in first and "1021_uuv_hippocampus" in first, first
        peer = Px4Peer(("127.0.0.1", port), boot_frames=50, timeout=20.0)
        for _ in range(50):
            peer.frame()
        armed = [a for a in answers if a[1] & 128]
        for controls, mode in armed[:450]:
            peer.answer(peer.next_sensor(), armed=True, controls=controls)
        out, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    assert "frames 500" in out and "REFUSED" not in err


def test_cli_without_a_map_for_the_vehicle_says_what_to_do():
    import subprocess
    r = subprocess.run([sys.executable, "-m", "marine_sim.cli.main", "hil", "uris", "--autopilot",
                        "px4", "--port", "0", "--duration", "0.1"], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 2
    assert "no px4 channel map for vehicle `uris`" in r.stderr and "--map" in r.stderr
