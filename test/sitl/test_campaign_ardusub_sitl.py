"""An ArduSub-in-the-loop campaign against the real binary: every sample boots its own ArduSub
SITL on the drawn BlueROV2 Heavy (buoyancy, current, PSC_POSZ_P and ATC_ANG_YAW_P drawn),
ALT_HOLD at 5 m, then a 1 m step. A `dask scheduler` and two `dask worker` processes (no
nanny) on 127.0.0.1, each with its own SITL instance; one worker is SIGKILLed mid-campaign:
every sample still has its row, its SITL dies with it, and the metrics are plausible.

Needs MARINE_SIM_ARDUSUB_SITL (+ MARINE_SIM_ARDUSUB_DEFAULTS); `make sitl-test`.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from support.timing import slack

from conftest import require_env, require_private_network

pytest.importorskip("distributed")

from marine_sim.campaign import autopilot                      # noqa: E402
from marine_sim.campaign.execute import run_campaign            # noqa: E402
from marine_sim.campaign.results import summary_text            # noqa: E402
from marine_sim.campaign.sample import draw                     # noqa: E402
from marine_sim.campaign.spec import parse_spec                 # noqa: E402

BIN = Path(sys.executable).parent
SAMPLES = 3
RAW = {"vehicle": "bluerov2_heavy", "samples": SAMPLES, "seed": 11,
       "parameters": {"hydrostatics.displaced_volume": {"dist": "uniform", "low": 0.01206,
                                                        "high": 0.01474}},
       "environment": {"current": [{"dist": "uniform", "low": 0.0, "high": 0.3}, 0, 0]},
       "initial": {"yaw": {"dist": "uniform", "low": -3.14159, "high": 3.14159}},
       "scenario": {"type": "ardusub_alt_hold", "depth": 5.0, "step": 1.0,
                    "arm_time": 45.0, "hold_settle": 15.0, "hold_window": 10.0,
                    "step_duration": 20.0, "frame_rate": 400, "speedup": 100,
                    "timeout": 3600,
                    "parameters": {"PSC_POSZ_P": {"dist": "uniform", "low": 2.0, "high": 4.0},
                                   "ATC_ANG_YAW_P": {"dist": "uniform", "low": 3.0,
                                                     "high": 6.0}}}}


def free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def sitl_children(parent: int) -> list:
    """Pids of the ardusub processes whose parent is ``parent``."""
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            argv = (d / "cmdline").read_bytes().split(b"\0")
            ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
        if ppid == parent and argv and argv[0].endswith(b"ardusub"):
            out.append(int(d.name))
    return out


def running(pid: int) -> bool:
    try:
        state = (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state != "Z"


@pytest.fixture
def cluster(tmp_path):
    require_env("MARINE_SIM_ARDUSUB_SITL")
    require_private_network()
    from distributed import Client
    from support.timing import slack

    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "MARINE_SIM_SITL_LOCK_DIR": str(tmp_path / "locks")}
    procs = [subprocess.Popen([str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port",
                               str(port), "--no-dashboard"], env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        workers = [subprocess.Popen(
            [str(BIN / "dask"), "worker", address, "--nthreads", "1", "--no-nanny",
             "--host", "127.0.0.1", "--no-dashboard", "--name", f"w{i}"], env=env,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for i in range(2)]
        procs += workers
        with Client(address, timeout=slack(60)) as client:     # a loaded machine starts slowly
            client.wait_for_workers(2, timeout=slack(120))
            yield client, workers
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                p.terminate()
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def test_alt_hold_campaign_on_two_workers_survives_a_killed_worker(cluster, tmp_path):
    client, workers = cluster
    spec = parse_spec(RAW, "alt_hold.yaml")
    slots = client.run(lambda: autopilot.worker_slot().instance)
    assert len(set(slots.values())) == 2, slots            # one instance (ports) per worker
    out = tmp_path / "alt_hold"
    done: dict = {}
    first = threading.Event()
    t0 = time.monotonic()
    thread = threading.Thread(target=lambda: done.update(rows=run_campaign(
        spec, out, client=client, progress=False, on_chunk=lambda n: first.set())))
    thread.start()
    # kill a worker while it flies a sample, after the first row: whichever worker runs a
    # SITL then (after one of three samples is done, another is in flight for a minute or
    # more; which worker flies it is Dask's choice, so the victim is picked when it does)
    assert first.wait(slack(900)), "no sample finished"
    end = time.monotonic() + slack(120)
    victim = None
    while victim is None and time.monotonic() < end:
        victim = next((w for w in workers if sitl_children(w.pid)), None)
        time.sleep(0.2)
    assert victim is not None, "no worker flew a sample after the first row"
    orphans = sitl_children(victim.pid)
    os.kill(victim.pid, signal.SIGKILL)
    victim.wait(10)
    end = time.monotonic() + 10
    while any(running(p) for p in orphans) and time.monotonic() < end:
        time.sleep(0.1)
    assert orphans and not any(running(p) for p in orphans)   # its SITL died with it
    thread.join(slack(1800))
    assert not thread.is_alive()
    wall = time.monotonic() - t0
    rows = done["rows"]
    print(f"\n{summary_text(spec, out)}\nwall {wall:.0f} s for {SAMPLES} samples on 2 workers "
          f"(one killed); load {os.getloadavg()[0]:.1f}")
    assert [r["sample"] for r in rows] == list(range(SAMPLES))
    for r in rows:
        assert r["error"] == "", r["error"]
        want = draw(spec, r["sample"])                      # the same draws on any worker
        assert {k: r[k] for k in want} == want
        # ALT_HOLD holds its own depth estimate near the target, with noise-level sigma
        # (SITL's baro noise); the true depth moves by the closed form of the step: SITL's
        # baro takes 1024 kg/m^3 x 9.80665 m/s^2 per metre, ArduSub reads 9800 Pa per metre
        # (BARO_SPEC_GRAV 1), so 1 m on its gauge is 0.9759 m; the heading is held under the
        # current
        assert abs(r["hold_sensed_depth_error"]) < 0.25 and r["hold_depth_sigma"] < 0.1
        assert abs(r["hold_depth_error"]) < 0.5 and r["step_depth_sigma"] < 0.1
        moved = 1.0 + r["step_depth_error"] - r["hold_depth_error"]
        assert moved == pytest.approx(9800 / (1024 * 9.80665), abs=0.15)
        # rise is 10-90 % and settling is from the step into the 15 % band, so neither
        # bounds the other: each is positive and within the step's 20 s
        assert 0 < r["step_rise_time"] < 20.0 and 0 < r["step_settling_time"] < 20.0
        assert r["heading_error_max"] < 10.0
