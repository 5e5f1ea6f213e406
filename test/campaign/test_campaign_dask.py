"""Campaigns on Dask distributed: the same numbers with any worker count and chunking, resume
from the results folder, rows on disk as chunks finish, and a real `dask scheduler` + `dask
worker` cluster on 127.0.0.1 that loses a worker (SIGKILL) mid-campaign without losing a sample
or recomputing a finished chunk, a Ctrl-C'd sweep (on that cluster and on the default
LocalCluster) that keeps its finished rows quietly and resumes, and one-line errors for bad
scheduler addresses."""
from __future__ import annotations

import math
import os
import re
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
from marine_sim.campaign.execute import (check_scheduler, client_for,  # noqa: E402
                                         run_campaign, run_local)
from marine_sim.campaign.spec import parse_spec                      # noqa: E402
from marine_sim.errors import MarineSimError                         # noqa: E402
from support.timing import slack, wait_until                            # noqa: E402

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
    with client_for(workers=1) as client:
        assert_no_dashboard(client)
        one = run_campaign(spec, tmp_path / "one.parquet", chunk=5, progress=False,
                           client=client)
    two = run_campaign(spec, tmp_path / "two.parquet", workers=2, chunk=2, progress=False)
    assert one == reference and two == reference
    assert results.read_rows(tmp_path / "two.parquet", spec) == reference


def assert_no_dashboard(client):
    """The scheduler's HTTP endpoint (health, metrics) is on a free loopback port, not 8787,
    and serves no dashboard pages."""
    import urllib.error
    import urllib.request

    port = client.scheduler_info().get("services", {}).get("dashboard")
    assert port != 8787
    if port:
        with pytest.raises(urllib.error.HTTPError) as err:
            urllib.request.urlopen(f"http://127.0.0.1:{port}/status", timeout=10)
        assert err.value.code == 404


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


def sigint_default():
    """In the child: SIGINT at its default, as a terminal's foreground job has it (a pytest
    started in the background of a non-interactive shell ignores SIGINT, and its children
    would inherit that)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


class StderrPump:
    """Reads a process's stderr in a thread as it comes; ``progress(total)``: the largest
    ``done/total`` count the sweep's progress bar has printed so far (0 before any)."""

    def __init__(self, proc):
        self.proc, self.buf = proc, bytearray()
        self.thread = threading.Thread(target=self._pump, daemon=True)
        self.thread.start()

    def _pump(self):
        for part in iter(lambda: self.proc.stderr.read1(4096), b""):
            self.buf.extend(part)

    def progress(self, total: int) -> int:
        return max((int(n) for n in re.findall(rb"\| *(\d+)/%d" % total, bytes(self.buf))),
                   default=0)

    def join(self) -> str:
        """All of stderr (after the process exited), as text."""
        self.thread.join(timeout=slack(30))
        return bytes(self.buf).decode(errors="replace")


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
        with Client(address, timeout=slack(60)) as client:
            client.wait_for_workers(2, timeout=slack(60))
            yield address, client, workers
    finally:
        stop(procs)


def computed(client, spec):
    """A counter of the times the scheduler saw a task of this spec's campaign finish (a
    plugin installed on it now): counts a chunk run twice twice, and finished chunks that the
    client has already released too."""
    prefix = f"sweep-{spec.digest}-"
    name = f"count-{prefix}{time.monotonic_ns()}"

    def install(dask_scheduler):
        from distributed.diagnostics.plugin import SchedulerPlugin

        class Count(SchedulerPlugin):
            def __init__(self):
                self.name, self.n = name, 0

            def transition(self, key, start, finish, *args, **kwargs):
                if finish == "memory" and str(key).startswith(prefix):
                    self.n += 1

        dask_scheduler.add_plugin(Count())

    client.run_on_scheduler(install)
    return lambda: client.run_on_scheduler(lambda dask_scheduler: dask_scheduler.plugins[name].n)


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
    received = threading.Event()
    runs = computed(client, spec)
    thread = threading.Thread(target=lambda: done.update(rows=run_campaign(
        spec, chunk=1, client=client, progress=False,
        on_chunk=lambda n: n >= 4 and received.set())))
    thread.start()
    received.wait(timeout=slack(120))
    os.kill(workers[0].pid, signal.SIGKILL)
    workers[0].wait(timeout=10)
    thread.join(timeout=slack(180))
    assert not thread.is_alive()
    assert received.is_set()
    assert len(client.scheduler_info()["workers"]) == 1
    rows = done["rows"]
    assert [r["sample"] for r in rows] == list(range(80))
    # released once received: the dead worker's finished chunks are not run again; only
    # those it was running, or had finished but the client had not fetched yet, may be
    assert 80 <= runs() <= 80 + 2
    check = [0, 17, 42, 79]
    assert [rows[i] for i in check] == run_local(spec, check)


def test_no_task_needs_data_the_scheduler_cannot_recompute(cluster):
    """A task that needs scattered data (no run_spec: the scheduler cannot recompute it)
    is cancelled once the worker holding its last replica dies, and the active memory
    manager (on by default) soon leaves a broadcast one replica; so no campaign task may
    depend on such data. Checked on the scheduler as each task starts."""
    _, client, _ = cluster
    spec = make_spec(seed=9)
    prefix = f"sweep-{spec.digest}-"
    name = f"deps-{prefix}{time.monotonic_ns()}"

    def install(dask_scheduler):
        from distributed.diagnostics.plugin import SchedulerPlugin

        class Deps(SchedulerPlugin):
            def __init__(self):
                self.name, self.started, self.unrecomputable = name, 0, []

            def transition(self, key, start, finish, *args, **kwargs):
                if finish == "processing" and str(key).startswith(prefix):
                    self.started += 1
                    ts = dask_scheduler.tasks[key]
                    self.unrecomputable += [str(d.key) for d in ts.dependencies
                                            if d.run_spec is None]

        dask_scheduler.add_plugin(Deps())

    client.run_on_scheduler(install)
    rows = run_campaign(spec, chunk=3, client=client, progress=False)
    assert [r["sample"] for r in rows] == list(range(12))
    started, unrecomputable = client.run_on_scheduler(
        lambda dask_scheduler: (dask_scheduler.plugins[name].started,
                                dask_scheduler.plugins[name].unrecomputable))
    assert started >= 4 and unrecomputable == []


def test_an_interrupted_sweep_keeps_its_rows_and_resumes(cluster, tmp_path):
    address, _client, _ = cluster
    raw = dict(RAW, samples=100, integration_step=0.002,
               scenario=dict(RAW["scenario"], duration=40.0))
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(raw))
    out = tmp_path / "r.parquet"
    cmd = [str(BIN / "marine-sim"), "sweep", str(path), "--out", str(out), "--scheduler",
           address, "--chunk", "1"]
    spec = parse_spec(yaml.safe_load(path.read_text()), str(path))
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            preexec_fn=sigint_default)
    pump = StderrPump(proc)
    try:
        # interrupted once the sweep itself has received a row (its progress bar says so)
        wait_until(lambda: pump.progress(100) >= 1 or proc.poll() is not None, slack(120),
                   step=0.05)
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=slack(60))
        err = pump.join()
    finally:
        stop([proc])
    assert proc.returncode == 130, err
    assert "interrupted" in err and "--resume" in err
    kept = results.read_rows(out, spec)
    assert 1 <= len(kept) < 100        # what the sweep had received when interrupted
    resumed = subprocess.run(cmd + ["--resume", "--no-progress"], capture_output=True,
                             text=True, timeout=slack(180))
    assert resumed.returncode == 0, resumed.stderr
    rows = results.read_rows(out, spec)
    assert [r["sample"] for r in rows] == list(range(100))
    assert {r["sample"]: r for r in rows}[kept[-1]["sample"]] == kept[-1]
    assert "tactical_diameter" in resumed.stdout and "SRC" in resumed.stdout


def test_rows_reach_disk_as_chunks_finish_and_resume_reads_them(cluster, tmp_path):
    """Every finished chunk is on disk within flush_rows rows (the client holds no more), in
    part files; a resume of a complete folder runs nothing."""
    _, client, _ = cluster
    spec = make_spec(samples=20)
    out = tmp_path / "r.parquet"
    lag = []

    def on_chunk(done):
        on_disk = sum(len(results.read_table(p, ["sample"])) for p in results.parts(out))
        lag.append(done - on_disk)

    run = run_campaign(spec, out, chunk=2, client=client, progress=False, keep_rows=False,
                       flush_rows=4, on_chunk=on_chunk)
    assert run.samples == 20 and run.ran == 20 and len(lag) == 10
    assert max(lag) < 4 and lag[-1] <= 2
    assert len(results.parts(out)) == len(run.write_s) >= 5
    assert results.read_rows(out, spec) == run_local(spec)
    again = run_campaign(spec, out, resume=True, client=client, progress=False,
                         keep_rows=False)
    assert again.ran == 0 and again.samples == 20


@pytest.mark.parametrize("address, words", [
    ("127.0.0.1:notaport", "port 'notaport' is not a number"),
    ("tcp://127.0.0.1:99999", "is not a number in 1-65535"),
    ("tcp://10.1.2.3:8786", "loopback only"),
    ("tls://127.0.0.1:8786", "only tcp://"),
    ("nohost", "not HOST:PORT"),
])
def test_a_malformed_scheduler_address_is_one_line_naming_it(address, words):
    with pytest.raises(MarineSimError) as err:
        check_scheduler(address)
    assert str(err.value).startswith(f"--scheduler {address}: ") and words in str(err.value)
    assert "\n" not in str(err.value)


def test_sweep_on_a_closed_port_fails_in_one_line_with_exit_2(tmp_path):
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(RAW))
    port = free_port()                 # nothing listens there
    t0 = time.monotonic()
    proc = subprocess.run([str(BIN / "marine-sim"), "sweep", str(path), "--out",
                           str(tmp_path / "r.parquet"), "--scheduler",
                           f"tcp://127.0.0.1:{port}"], capture_output=True, text=True,
                          timeout=slack(120))
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert f"--scheduler tcp://127.0.0.1:{port}: cannot connect" in lines[0]
    assert time.monotonic() - t0 < slack(30)   # not Dask's 30 s connect retry loop


def test_ctrl_c_on_the_local_cluster_is_quiet_and_keeps_the_rows(tmp_path):
    """SIGINT to the sweep's whole process group (as a terminal's Ctrl-C): exit 130, one
    message (no worker tracebacks, no scheduler log), the received rows on disk."""
    raw = dict(RAW, samples=200, integration_step=0.002,
               scenario=dict(RAW["scenario"], duration=40.0))
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(raw))
    out = tmp_path / "r.parquet"
    proc = subprocess.Popen([str(BIN / "marine-sim"), "sweep", str(path), "--out", str(out),
                             "--workers", "1", "--chunk", "1"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, start_new_session=True,
                            preexec_fn=sigint_default)
    err = StderrPump(proc)
    try:
        wait_until(lambda: proc.poll() is not None or err.progress(200) >= 3, slack(180),
                   step=0.05)
        os.killpg(proc.pid, signal.SIGINT)
        proc.wait(timeout=slack(60))
        text = err.join()
    finally:
        stop([proc])
    assert proc.returncode == 130, text
    lines = [ln for ln in re.split(r"[\r\n]+", text) if ln.strip() and "sweep:" not in ln[:7]]
    assert lines == [] or all("interrupted" in ln for ln in lines), text
    assert "Traceback" not in text and "ERROR" not in text
    assert "interrupted:" in text and "--resume" in text
    kept = results.read_rows(out, parse_spec(yaml.safe_load(path.read_text()), str(path)))
    assert 3 <= len(kept) < 200
