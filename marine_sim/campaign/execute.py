"""Running a campaign on Dask distributed: a LocalCluster by default, or an existing scheduler.

Samples are grouped in chunks (one Dask task each); a chunk's rows depend only on the spec and
the sample indices (:mod:`marine_sim.campaign.sample`), so any chunking, worker count or
completion order gives the same table. The client keeps a bounded window of tasks in flight
(``4 x workers``, submitted as others finish), appends each finished chunk's rows to the
results folder (:class:`marine_sim.campaign.results.ResultsWriter`: a part per
``flush_rows`` rows or ``checkpoint_s`` seconds, and on Ctrl-C or failure) and then drops the
chunk's future, so the scheduler forgets the result: neither the client's nor the workers'
memory grows with N, and a worker that dies loses only the chunks it was running (the
scheduler re-runs those elsewhere, ``distributed.scheduler.allowed-failures``), never
finished ones. ``resume`` runs the samples not on disk.
"""
from __future__ import annotations

import ipaddress
import logging
import math
import os
import signal
import socket
import sys
import uuid
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from marine_sim.campaign.spec import CampaignSpec
from marine_sim.errors import MarineSimError

CONNECT_TIMEOUT_S = 5.0     # a scheduler that does not answer within this is reported


class CampaignInterrupted(MarineSimError):
    """Ctrl-C during a campaign; ``done``: samples on disk (or in ``rows`` without a file)."""

    def __init__(self, done: int, out, rows=None):
        self.done, self.rows = done, rows
        super().__init__(f"interrupted: {done} samples finished"
                         + (f" and kept in {out} (--resume continues)" if out else ""))


@dataclass
class CampaignRun:
    """What a campaign wrote (``run_campaign(..., keep_rows=False)``): ``samples`` on disk in
    ``out``, ``ran`` of them in this run; ``write_s``: seconds per part written (the last
    1000); ``peak_in_flight``: most tasks submitted at once."""

    out: Path
    samples: int
    ran: int
    chunk: int
    write_s: list = field(default_factory=list)
    peak_in_flight: int = 0


def require_sweep_deps() -> None:
    """MarineSimError naming the missing package when the `sweep` extra is not installed."""
    import importlib.util

    missing = [m for m in ("distributed", "pyarrow", "tqdm") if importlib.util.find_spec(m) is None]
    if missing:
        raise MarineSimError(f"marine-sim sweep needs {', '.join(missing)}: pip install "
                             "'marine_sim[sweep]' (dask[distributed], pyarrow, tqdm)")


def chunks(indices, size: int) -> list:
    return [indices[i:i + size] for i in range(0, len(indices), size)]


def check_scheduler(address: str, timeout: float = CONNECT_TIMEOUT_S) -> str:
    """``tcp://HOST:PORT`` of a Dask scheduler on this machine's loopback that accepts a TCP
    connection within ``timeout`` s, or a MarineSimError of one line naming the address and
    what failed (a malformed address, a host off loopback, a refused or silent port)."""
    text = str(address).strip()
    rest = text[len("tcp://"):] if text.startswith("tcp://") else text
    if "://" in rest:
        raise MarineSimError(f"--scheduler {text}: only tcp:// addresses are supported")
    host, sep, port_text = rest.rpartition(":")
    host = host.strip("[]")
    if not sep or not host:
        raise MarineSimError(f"--scheduler {text}: not HOST:PORT (e.g. tcp://127.0.0.1:8786)")
    if not port_text.isdigit() or not 0 < int(port_text) < 65536:
        raise MarineSimError(f"--scheduler {text}: port {port_text!r} is not a number in "
                             "1-65535")
    port = int(port_text)
    try:
        loopback = host == "localhost" or ipaddress.ip_address(host).is_loopback
    except ValueError:
        loopback = False
    if not loopback:
        raise MarineSimError(f"--scheduler {text}: campaigns run on this machine's loopback "
                             "only (127.0.0.1, ::1 or localhost)")
    try:
        with socket.create_connection((host, port), timeout=timeout):
            pass
    except socket.timeout:
        raise MarineSimError(f"--scheduler {text}: no answer within {timeout:g} s") from None
    except OSError as exc:
        raise MarineSimError(f"--scheduler {text}: cannot connect "
                             f"({exc.strerror or exc})") from None
    return f"tcp://{'[' + host + ']' if ':' in host else host}:{port}"


@contextmanager
def _quiet_distributed(level=logging.CRITICAL):
    """Dask's own loggers above ``level`` only (its connection retries and shutdown noise);
    the campaign reports what failed in one line itself."""
    loggers = [logging.getLogger(n) for n in ("distributed", "tornado", "asyncio")]
    old = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(level)
    try:
        yield
    finally:
        for lg, lv in zip(loggers, old):
            lg.setLevel(lv)


@contextmanager
def _workers_ignore_sigint():
    """Worker processes started in here inherit SIGINT ignored: a Ctrl-C at the terminal (sent
    to the whole process group) stops the client alone, which then closes the cluster, instead
    of every worker printing its own traceback."""
    try:
        old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:               # not the main thread: nothing to protect
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


@contextmanager
def client_for(scheduler: str | None = None, workers: int | None = None,
               dashboard: str | None = None):
    """A distributed Client: to ``scheduler`` (tcp://HOST:PORT on loopback, checked first:
    one-line MarineSimError) when given, else to a fresh LocalCluster of ``workers``
    single-threaded processes (default: all cores) on 127.0.0.1, closed on exit. No dashboard
    unless ``dashboard`` (``127.0.0.1:PORT``) asks for one (the scheduler's HTTP endpoint then
    sits on a free loopback port)."""
    require_sweep_deps()
    from distributed import Client, LocalCluster

    if scheduler:
        address = check_scheduler(scheduler)
        with _quiet_distributed():
            try:
                client = Client(address, timeout=CONNECT_TIMEOUT_S)
            except (OSError, TimeoutError) as exc:
                raise MarineSimError(f"--scheduler {scheduler}: no Dask scheduler answered "
                                     f"within {CONNECT_TIMEOUT_S:g} s ({type(exc).__name__}: "
                                     f"{str(exc).splitlines()[0] if str(exc) else ''})"
                                     ) from None
        with client:
            yield client
        return
    n = workers or os.cpu_count() or 1
    web = {"dashboard": bool(dashboard), "dashboard_address": dashboard or "127.0.0.1:0"}
    with _quiet_distributed():
        with _workers_ignore_sigint():
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                   host="127.0.0.1", silence_logs=logging.CRITICAL,
                                   scheduler_kwargs=web)
        try:
            with Client(cluster) as client:
                if dashboard:
                    import importlib.util

                    hint = ("" if importlib.util.find_spec("bokeh") else
                            " (no pages: the dashboard needs bokeh, pip install bokeh)")
                    print(f"dashboard: {client.dashboard_link}{hint}", file=sys.stderr)
                yield client
        finally:
            cluster.close()


def run_campaign(spec: CampaignSpec, out=None, *, scheduler: str | None = None,
                 workers: int | None = None, chunk: int | None = None, resume: bool = False,
                 progress: bool = True, checkpoint_s: float = 10.0, client=None,
                 keep_rows: bool = True, flush_rows: int = 10000, dashboard: str | None = None,
                 on_chunk=None):
    """Run every sample not already in ``out`` (when ``resume``), appending rows to ``out`` (a
    results folder, :mod:`marine_sim.campaign.results`) as chunks finish. Returns all rows
    sorted by sample (``keep_rows``, read back from ``out``: for small campaigns), else a
    :class:`CampaignRun` (memory independent of N). ``client``: an existing distributed
    Client (then ``scheduler``/``workers`` are not used); ``on_chunk(samples_done)`` is called
    after each chunk."""
    from marine_sim.campaign import results
    from marine_sim.campaign.autopilot_spec import is_autopilot

    require_sweep_deps()
    if out is None and not keep_rows:
        raise ValueError("keep_rows=False needs an out folder")
    done = (results.done_samples(out, spec) if (resume and out and Path(out).exists())
            else np.zeros(spec.total, dtype=bool))
    todo = np.flatnonzero(~done)
    sink = _Sink(spec, out, fresh=not resume, flush_rows=flush_rows, flush_s=checkpoint_s)
    state = _State(int(done.sum()), on_chunk)
    if len(todo) and client is not None:
        _run(client, spec, todo, sink, chunk, progress, state)
    elif len(todo):
        if scheduler is None and not is_autopilot(spec):
            # the first sample here: compiles (or loads) the kernels once into the on-disk
            # cache that the LocalCluster's workers then load, instead of each compiling its own
            from marine_sim.campaign.batched import run_chunk

            sink.add(run_chunk(spec, todo[:1].tolist()), state)
            todo = todo[1:]
        if len(todo):
            with client_for(scheduler, workers, dashboard) as c:
                _run(c, spec, todo, sink, chunk, progress, state)
    sink.flush()
    if keep_rows:
        return sink.rows() if out is None else results.read_rows(out, spec)
    return CampaignRun(Path(out), state.done, state.ran, state.chunk,
                       list(sink.writer.write_s), state.peak)


class _State:
    def __init__(self, done, on_chunk):
        self.done, self.ran, self.chunk, self.peak, self.on_chunk = done, 0, 0, 0, on_chunk


class _Sink:
    """The rows' destination: the results folder's writer, or a list without ``out``."""

    def __init__(self, spec, out, **kw):
        from marine_sim.campaign import results

        self.writer = results.ResultsWriter(out, spec, **kw) if out else None
        self._rows: list = []
        self.out = out

    def add(self, rows, state) -> int:
        n = rows.num_rows if hasattr(rows, "num_rows") else len(rows)   # a Table or a list
        if self.writer is not None:
            self.writer.add(rows)
        else:
            self._rows.extend(rows.to_pylist() if hasattr(rows, "num_rows") else rows)
        state.done += n
        state.ran += n
        if state.on_chunk is not None:
            state.on_chunk(state.done)
        return n

    def flush(self) -> None:
        if self.writer is not None:
            self.writer.flush()

    def rows(self) -> list:
        return sorted(self._rows, key=lambda r: r["sample"])


def default_chunk(n_todo: int, n_workers: int) -> int:
    """About 4 tasks per worker, at most max(20, n_todo / 1000) samples each: small campaigns
    get small chunks (a killed worker loses at most its running chunk; the progress bar
    moves), large ones about 1,000 tasks, so the scheduler's round trip per task (15-17 ms
    measured on a loaded 2-core machine, bench/bench_campaign.py) stays a small share of a
    chunk even of millisecond samples."""
    return max(1, min(max(20, n_todo // 1000), math.ceil(n_todo / (4 * n_workers))))


def _run(client, spec, todo, sink, chunk, progress, state) -> None:
    from distributed import as_completed

    from marine_sim.campaign.autopilot_spec import is_autopilot
    from marine_sim.campaign.batched import run_chunk_table

    n_workers = max(1, len(client.scheduler_info().get("workers", {})))
    # a sample with an autopilot takes a minute: one per task, so a lost worker loses one
    size = chunk or (1 if is_autopilot(spec) else default_chunk(len(todo), n_workers))
    state.chunk = size
    window = 4 * n_workers
    # the spec travels inside every task (a few kB), not as scattered data: the scheduler
    # cannot recompute scattered data, and its active memory manager (ReduceReplicas, on by
    # default) soon leaves one replica of a broadcast; a worker killed while it holds that one
    # takes it with it and every task still to run is cancelled ("already forgotten")
    run_id = uuid.uuid4().hex[:8]      # keys unique per run: never another run's result
    starts = iter(range(0, len(todo), size))
    queue = as_completed(loop=client.loop)

    def submit() -> bool:
        start = next(starts, None)
        if start is None:
            return False
        part = todo[start:start + size].tolist()
        queue.add(client.submit(run_chunk_table, spec, part, pure=False,
                                key=f"sweep-{spec.digest}-{run_id}-{part[0]}"))
        return True

    while queue.count() < window and submit():
        pass
    state.peak = queue.count()
    bar = _bar(spec.total, state.done, progress)
    try:
        for future in queue:
            table = future.result()
            del future                   # released: the scheduler forgets the finished chunk
            bar.update(sink.add(table, state))
            submit()
            state.peak = max(state.peak, queue.count())
    except KeyboardInterrupt:
        _cancel(client, queue)
        sink.flush()
        raise CampaignInterrupted(state.done, sink.out,
                                  None if sink.writer else sink.rows()) from None
    except BaseException:
        _cancel(client, queue)
        sink.flush()
        raise
    finally:
        bar.close()


def _cancel(client, queue) -> None:
    pending = list(queue.futures) + list(queue.queue.queue)
    queue.clear()
    if pending:
        client.cancel(pending)


def run_local(spec: CampaignSpec, indices=None, chunk: int = 0) -> list:
    """The rows of ``indices`` (default: all) in this process, no Dask: one sample after the
    other (``chunk`` 0, the reference), or ``chunk`` samples at a time through
    :func:`marine_sim.campaign.batched.run_chunk` (in the batch kernel, on every core). The
    rows are the same."""
    from marine_sim.campaign.batched import run_chunk
    from marine_sim.campaign.sample import run_sample

    from marine_sim.campaign.autopilot_spec import is_autopilot

    indices = list(range(spec.total) if indices is None else indices)
    if is_autopilot(spec):          # one SITL after the other, whatever the chunk
        return run_chunk(spec, indices)
    if chunk:
        return [row for part in chunks(indices, chunk) for row in run_chunk(spec, part)]
    return [run_sample(spec, i) for i in indices]


def _bar(total, initial, enabled):
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="sample", disable=not enabled,
                file=sys.stderr, smoothing=0.1, desc="sweep")
