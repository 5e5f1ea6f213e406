"""Replaying a recorded ArduSub SITL JSON exchange (the traces of test/data/traces/, described in
its README) into a fresh :class:`ArduPilotJsonLink` without the binary: the recording's
BlueROV2 Heavy plant, each recorded servo packet sent on 127.0.0.1 in order and our reply read
back; the undriven twin that boot frames are checked against; and the displacement over a
phase of held pulses. Positions are NED, m; one frame is 1/1200 s (ArduSub's lockstep rate)."""
from __future__ import annotations

import gzip
import json
import socket
import struct
import threading
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from marine_sim.autopilot import PlantConfig, SimPlant, load_channel_map
from marine_sim.autopilot.ardupilot_json import ArduPilotJsonLink
from marine_sim.vehicle.file import load_vehicle

from support.timing import slack

TRACES = Path(__file__).resolve().parents[1] / "data" / "traces"
VEHICLE = "bluerov2_heavy"
FRAME_S = 1.0 / 1200


def read_records(name: str) -> list[dict]:
    """Every record of ``test/data/traces/<name>`` (gzipped JSON lines), in order."""
    with gzip.open(TRACES / name, "rt") as f:
        return [json.loads(line) for line in f]


def plant(seed: int, start: Sequence[float]) -> SimPlant:
    """The recording's plant: the Heavy at ``start`` (N, E, D in m) with sensor seed ``seed``."""
    return SimPlant(load_vehicle(VEHICLE), seed=seed,
                    config=PlantConfig(start_position=tuple(start)))


def replay_servo_packets(packets: Iterable[tuple[int, int, int, Sequence[int]]], *, seed: int,
                         start: Sequence[float]) -> tuple[ArduPilotJsonLink, list[dict]]:
    """Send each ``(magic, frame_rate, frame_count, pwm[16])`` to a fresh link over the
    recording's plant, one at a time, and read our JSON reply to each.

    Returns the link (closed; its ``status`` counters stay readable) and the replies in order."""
    p = plant(seed, start)
    link = ArduPilotJsonLink(p, load_channel_map(VEHICLE, "ardupilot", p.vehicle), port=0)
    stop = threading.Event()
    th = threading.Thread(target=link.serve, kwargs=dict(should_stop=stop.is_set), daemon=True)
    th.start()
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    # the first reply may wait for the physics kernels to compile (seconds of CPU, more on a
    # loaded machine); later ones only for a step
    sock.settimeout(slack(30.0))
    replies = []
    try:
        for magic, rate, count, pwm in packets:
            sock.sendto(struct.pack("<HHI16H", magic, rate, count, *pwm), link.address)
            replies.append(json.loads(sock.recv(4096).decode()))
            sock.settimeout(slack(5.0))
    finally:
        stop.set()
        th.join(3)
        link.close()
        sock.close()
    return link, replies


def neutral_twin_positions(*, seed: int, start: Sequence[float], frames: int,
                           at: Iterable[int]) -> dict[int, np.ndarray]:
    """A twin of the replayed plant stepped ``frames`` frames with neutral (1500 us) pulses:
    its N, E, D (m) after each frame index in ``at`` (0-based)."""
    twin = plant(seed, start)
    neutral = twin.pwm_window[:, 1].copy()
    want = set(at)
    seen = {}
    for k in range(frames):
        twin.step(FRAME_S, neutral, "pwm")
        if k in want:
            seen[k] = twin.sim.state_vector[:3].copy()
    return seen


def phase_displacement(pwms: Sequence[Sequence[int]], positions: Sequence[Sequence[float]],
                       pwm8: Sequence[int]) -> tuple[int, np.ndarray]:
    """Over the packets whose first eight pulses are ``pwm8``: how many there are, and the
    N, E, D displacement (m) from the reply to the first of them to the reply to the last."""
    ks = [k for k, pwm in enumerate(pwms) if list(pwm[:8]) == list(pwm8)]
    assert ks, f"no packet with pulses {list(pwm8)}"
    return len(ks), np.subtract(positions[ks[-1]], positions[ks[0]])
