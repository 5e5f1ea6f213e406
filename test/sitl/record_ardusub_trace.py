"""Record a short ArduSub SITL JSON exchange with our link into a gzip JSON Lines trace (not a
test module): the BlueROV2 Heavy served by ArduPilotJsonLink on UDP 9002, the binary started
as the ``ardusub`` fixture does, a pymavlink GCS on TCP 5760; boot, MANUAL, arm with neutral
sticks, 2 s dive (z = 200), 2 s forward (x = +500), neutral, disarm.

    # MARINE_SIM_ARDUSUB47_SITL / _DEFAULTS set as docs/sitl-builds.md says; as root:
    unshare -n bash -c 'ip link set lo up && .venv/bin/python test/sitl/record_ardusub_trace.py \
        "$MARINE_SIM_ARDUSUB47_SITL" "$MARINE_SIM_ARDUSUB47_DEFAULTS" test/data/traces/X.jsonl.gz'

Records (one JSON object a line, ``t`` = wall seconds since the first servo packet):
``{"t", "fc", "rate", "magic", "pwm": [16]}`` every servo packet the link stepped on, with
``"reply": {"timestamp", "position"}`` (what our link answered) on every 10th frame and on
every frame whose pulses changed; ``{"t", "event", ...}`` the GCS's steps and ArduSub's
STATUSTEXTs. The plant: ``PlantConfig(start_position=(0, 0, 5))``, seed 1, as
test_ardusub_sitl.py's ``make_link``.
"""
from __future__ import annotations

import gzip
import json
import struct
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE), str(HERE.parent)]

from sitl_tools import Gcs, Served  # noqa: E402

from marine_sim.autopilot import PlantConfig, SimPlant, load_channel_map  # noqa: E402
from marine_sim.autopilot.ardupilot_json import ArduPilotJsonLink  # noqa: E402
from marine_sim.autopilot.sitl import SitlProcess, ardusub_argv  # noqa: E402
from marine_sim.vehicle.file import load_vehicle  # noqa: E402

MANUAL = 19


def main(binary: str, defaults: str, out: str) -> int:
    vehicle = load_vehicle("bluerov2_heavy")
    plant = SimPlant(vehicle, seed=1, config=PlantConfig(start_position=(0.0, 0.0, 5.0)))
    link = ArduPilotJsonLink(plant, load_channel_map("bluerov2_heavy", "ardupilot", vehicle),
                             port=9002)
    records, t0, last = [], [None], [None]

    def now():
        return round(time.time() - (t0[0] or time.time()), 4)

    def on_frame(lk):
        magic, rate, fc = struct.unpack_from("<HHI", lk._buf)
        pwm = list(struct.unpack_from("<16H", lk._buf, 8))
        if t0[0] is None:
            t0[0] = time.time()
        rec = {"t": now(), "fc": fc, "rate": rate, "magic": magic, "pwm": pwm}
        if fc % 10 == 0 or pwm != last[0]:
            reply = json.loads(lk._last_reply.decode())
            rec["reply"] = {"timestamp": reply["timestamp"], "position": reply["position"]}
        last[0] = pwm
        records.append(rec)

    def event(name, **kw):
        records.append({"t": now(), "event": name, **kw})

    served = Served(link, on_frame)
    work = Path(tempfile.mkdtemp(prefix="ardusub-trace-"))
    proc = SitlProcess("ardusub", ardusub_argv(binary, 0, 1.0, (defaults,)), work)
    event("sitl started", argv_tail="--model JSON:127.0.0.1 -I0 --speedup 1 --defaults")
    gcs = Gcs.ardusub()
    try:
        gcs.wait_heartbeat(60)
        event("gcs connected tcp 5760")
        served.wait_sim_time(5.0, timeout=120)
        gcs.sticks(0, 0, 500, 0)
        event("manual_control 0,0,500,0")
        ack = gcs.command(176, 1, MANUAL)
        event("mode 19", result=None if ack is None else ack.result)
        ack = gcs.arm()
        event("arm", result=None if ack is None else ack.result)
        gcs.wait(gcs.armed, 10, "armed")
        event("armed seen in HEARTBEAT")
        for sticks, seconds in (((0, 0, 500, 0), 1.0), ((0, 0, 200, 0), 2.0),
                                ((500, 0, 500, 0), 2.0), ((0, 0, 500, 0), 1.0)):
            gcs.sticks(*sticks)
            event("manual_control " + ",".join(map(str, sticks)))
            served.wait_sim_time(plant.t + seconds, timeout=60)
        ack = gcs.disarm()
        event("disarm", result=None if ack is None else ack.result)
        served.wait_sim_time(plant.t + 0.5, timeout=30)
        for text in gcs.texts:
            event("statustext", text=text)
    finally:
        gcs.close()
        proc.stop()
        served.stop()
    records.sort(key=lambda r: r["t"])
    with gzip.open(out, "wt") as f:
        for r in records:
            f.write(json.dumps(r, separators=(",", ":")) + "\n")
    st = link.status
    print(f"{out}: {len(records)} records, {st.frames} frames, duplicates {st.duplicates}, "
          f"crossed {st.crossed_resends}, bad {st.bad_packets}, sim {plant.t:.2f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:4]))
