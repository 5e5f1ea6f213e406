"""The real ArduSub 4.1-dev servo packets (test/data/traces/ardusub_boot_arm_manual.jsonl.gz,
described in test/data/traces/README.md) replayed into the JSON link: the boot's
3,302 frames of 1000 us and the disarmed 1500 / 0 leave the BlueROV2 Heavy exactly undriven
(the trajectory of a twin stepped with neutral pulses); the recorded dive (ch5-8 1620 us)
then dives it and the recorded forward stick (1400 1400 1600 1600) surges it north.
(The PX4 trace is replayed in test_autopilot_px4_outputs.py.)"""
import numpy as np
import pytest

from support.ardupilot_trace import neutral_twin_positions, phase_displacement, read_records, \
    replay_servo_packets

TRACE = "ardusub_boot_arm_manual.jsonl.gz"
START = (0.0, 0.0, 3.0)
SEED = 2


@pytest.fixture(scope="module")
def replayed():
    """Replay every recorded packet; per packet: (pwm, the vehicle's N, E, D after it)."""
    recs = [r for r in read_records(TRACE) if "pwm" in r]
    link, replies = replay_servo_packets(
        ((r["magic"], r["frame_rate"], r["frame_count"], r["pwm"]) for r in recs),
        seed=SEED, start=START)
    return link, [(r["pwm"], reply["position"]) for r, reply in zip(recs, replies)]


def test_boot_and_disarmed_pulses_leave_it_exactly_undriven(replayed):
    link, out = replayed
    boot = [k for k, (pwm, _) in enumerate(out) if set(pwm[:8]) == {1000}]
    assert len(boot) == 3302 and boot == list(range(3302))
    armed_moves = next(k for k, (pwm, _) in enumerate(out) if max(pwm[:8]) > 1500)
    # the same frames with neutral pulses
    twin = neutral_twin_positions(seed=SEED, start=START, frames=armed_moves,
                                  at=(3301, armed_moves - 1))
    assert 3301 in twin and armed_moves - 1 in twin
    for k, position in twin.items():
        # to the reply's 9 significant digits: one driven frame moves it far more
        assert np.abs(np.subtract(out[k][1], position)).max() < 1e-7
    assert link.status.no_pulse >= 8 * 3302 and link.status.bad_packets == 0


def test_recorded_dive_and_forward_sticks_move_it_that_way(replayed):
    _link, out = replayed
    pwms, positions = [pwm for pwm, _ in out], [pos for _, pos in out]
    _, dive = phase_displacement(pwms, positions, [1500] * 4 + [1620] * 4)
    _, forward = phase_displacement(pwms, positions, [1400, 1400, 1600, 1600] + [1500] * 4)
    # after packet 4000 the trace keeps every 10th packet: each 3 s phase is 0.3 s of frames
    assert dive[2] > 0.005 and np.abs(dive[:2]).max() < 0.2 * dive[2]            # down
    assert forward[0] > 0.005 and abs(forward[1]) < 0.2 * forward[0]             # north
