"""Campaigns on Dask distributed: the same numbers with any worker count and chunking, resume
from the Parquet file, and a real `dask scheduler` + `dask worker` cluster on 127.0.0.1 that
loses a worker (SIGKILL) mid-campaign without losing a sample, and a Ctrl-C'd sweep that keeps
its finished rows and resumes."""
from __future__ import annotations

import math
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import yaml

pytest.importorskip("distributed")

from marine_sim.campaign import results                              # noqa: E402
from marine_sim.campaign.execute import run_campaign, run_local      # noqa: E402
from marine_sim.campaign.spec import parse_spec                      # noqa: E402
from marine_sim.errors import MarineSimError                         # noqa: E402

BIN = Path(sys.executable).parent
RAW = {"vehicle": "uris", "samples": 12, "seed": 4, "integration_step": 0.005,
       "parameters": {"damping.linear[5]": {"dist": "normal", "std": 0.2},
                      "added_mass[0]": {"dist": "uniform", "low": 4.5, "high": 6.0}},
       "initial": {"u": 0.5},
       "scenario": {"type": "turning_circle", "duration": 30.0, "approach_time": 2.0,
                    "approach": {"wrench": [8.0, 0, 0, 0, 0, 0]},
                    "steer": {"wrench": [0, 0, 0, 0, 0, 1.0]}, "steady_window": 5.0},
       "metrics": ["advance", "transfer", "tactical_diameter", "steady_turn_rate", "final_x"]}


def make_spec(**overrides):
    raw = dict(RAW)
    raw.update(overrides)
    return parse_spec(raw, "spec.yaml")


def test_same_rows_in_process_on_one_worker_and_on_two_with_other_chunks(tmp_path):
    spec = make_spec()
    reference = run_local(spec)
    assert all(r["error"] == "" and math.isfinite(r["tactical_diameter"]) for r in reference)
    one = run_campaign(spec, tmp_path / "one.parquet", workers=1, chunk=5, progress=False)
    two = run_campaign(spec, tmp_path / "two.parquet", workers=2, chunk=2, progress=False)
    assert one == reference and two == reference
    assert results.read_rows(tmp_path / "two.parquet", spec) == reference


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def stop(procs):
    """Stop in reverse start order (workers before their scheduler, so that none waits for a
    scheduler that is gone); SIGKILL what has not exited 5 s after SIGTERM."""
    for p in reversed(procs):
        if p.poll() is None:
            p.terminate()
        try:
            p.wait(timeout=5)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


@pytest.fixture(scope="module")
def cluster():
    """A `dask scheduler` and two `dask worker` processes (no nanny: a killed worker stays
    dead) on 127.0.0.1; every process is stopped however the tests end."""
    from distributed import Client

    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = []
    try:
        procs.append(subprocess.Popen(
            [str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port),
             "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        workers = [subprocess.Popen(
            [str(BIN / "dask"), "worker", address, "--nthreads", "1", "--no-nanny",
             "--host", "127.0.0.1", "--no-dashboard", "--name", f"w{i}"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for i in range(2)]
        procs += workers
        with Client(address, timeout=60) as client:
            client.wait_for_workers(2, timeout=60)
            yield address, client, workers
    finally:
        stop(procs)


def finished(client, spec) -> int:
    """Tasks of this spec's campaign done on the scheduler (not another test's, which the
    scheduler may still hold while it releases them)."""
    prefix = f"sweep-{spec.digest}-"
    return client.run_on_scheduler(lambda dask_scheduler: sum(
        1 for k, ts in dask_scheduler.tasks.items()
        if str(k).startswith(prefix) and ts.state == "memory"))


def test_resume_keeps_the_rows_it_has_and_runs_the_rest(cluster, tmp_path):
    _, client, _ = cluster
    spec = make_spec()
    reference = run_local(spec)
    out = tmp_path / "r.parquet"
    kept = [dict(r) for r in reference[:5]]
    kept[0]["advance"] = -1.0                 # marks a row that must not be recomputed
    results.write_rows(out, spec, kept)
    rows = run_campaign(spec, out, resume=True, client=client, progress=False)
    assert [r["sample"] for r in rows] == list(range(12))
    assert rows[0]["advance"] == -1.0 and rows[1:] == reference[1:]
    with pytest.raises(MarineSimError, match="another campaign"):
        run_campaign(make_spec(seed=5), out, resume=True, client=client)


def test_a_worker_killed_mid_campaign_loses_no_sample(cluster):
    address, client, workers = cluster
    spec = make_spec(samples=80, integration_step=0.002, scenario=dict(
        RAW["scenario"], duration=40.0))
    done: dict = {}
    thread = threading.Thread(target=lambda: done.update(rows=run_campaign(
        spec, chunk=1, client=client, progress=False)))
    thread.start()
    deadline = time.monotonic() + 120
    while finished(client, spec) < 4 and time.monotonic() < deadline and thread.is_alive():
        time.sleep(0.02)
    at_kill = finished(client, spec)
    os.kill(workers[0].pid, signal.SIGKILL)
    workers[0].wait(timeout=10)
    thread.join(timeout=180)
    assert not thread.is_alive()
    assert 4 <= at_kill < 80                          # killed mid-campaign
    assert len(client.scheduler_info()["workers"]) == 1
    rows = done["rows"]
    assert [r["sample"] for r in rows] == list(range(80))
    check = [0, 17, 42, 79]
    assert [rows[i] for i in check] == run_local(spec, check)


def test_an_interrupted_sweep_keeps_its_rows_and_resumes(cluster, tmp_path):
    address, client, _ = cluster
    raw = dict(RAW, samples=100, integration_step=0.002,
               scenario=dict(RAW["scenario"], duration=40.0))
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(raw))
    out = tmp_path / "r.parquet"
    cmd = [str(BIN / "marine-sim"), "sweep", str(path), "--out", str(out), "--scheduler",
           address, "--chunk", "1"]
    spec = parse_spec(yaml.safe_load(path.read_text()), str(path))
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while finished(client, spec) < 5 and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.02)
        time.sleep(0.3)         # the scheduler has them: give the sweep time to receive some
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        stop([proc])
    assert proc.returncode == 130, err
    assert "interrupted" in err and "--resume" in err
    kept = results.read_rows(out, spec)
    assert 1 <= len(kept) < 100        # what the sweep had received when interrupted
    resumed = subprocess.run(cmd + ["--resume", "--no-progress"], capture_output=True,
                             text=True, timeout=180)
    assert resumed.returncode == 0, resumed.stderr
    rows = results.read_rows(out, spec)
    assert [r["sample"] for r in rows] == list(range(100))
    assert {r["sample"]: r for r in rows}[kept[-1]["sample"]] == kept[-1]
    assert "tactical_diameter" in resumed.stdout and "SRC" in resumed.stdout
