"""Running a campaign on Dask distributed: a LocalCluster by default, or an existing scheduler.

Samples are grouped in chunks (one Dask task each); a chunk's rows depend only on the spec and
the sample indices (:mod:`marine_sim.campaign.sample`), so any chunking, worker count or
completion order gives the same table. A worker that dies mid-task has its tasks re-run
elsewhere by the scheduler (``distributed.scheduler.allowed-failures``); nothing is lost. The
finished rows are written to the Parquet file every ``checkpoint_s`` seconds and when the run
ends, is interrupted (Ctrl-C) or fails, so ``resume`` can continue from it.
"""
from __future__ import annotations

import math
import os
import sys
import time
import uuid
from contextlib import contextmanager
from pathlib import Path

from marine_sim.campaign.spec import CampaignSpec
from marine_sim.errors import MarineSimError


class CampaignInterrupted(MarineSimError):
    """Ctrl-C during a campaign; ``rows`` holds the finished samples (also written out)."""

    def __init__(self, rows, out):
        self.rows = rows
        super().__init__(f"interrupted: {len(rows)} samples finished"
                         + (f" and kept in {out} (--resume continues)" if out else ""))


def require_sweep_deps() -> None:
    """MarineSimError naming the missing package when the `sweep` extra is not installed."""
    import importlib.util

    missing = [m for m in ("distributed", "pyarrow", "tqdm") if importlib.util.find_spec(m) is None]
    if missing:
        raise MarineSimError(f"marine-sim sweep needs {', '.join(missing)}: pip install "
                             "'marine_sim[sweep]' (dask[distributed], pyarrow, tqdm)")


def chunks(indices, size: int) -> list:
    return [indices[i:i + size] for i in range(0, len(indices), size)]


@contextmanager
def client_for(scheduler: str | None = None, workers: int | None = None):
    """A distributed Client: to ``scheduler`` (tcp://HOST:PORT) when given, else to a fresh
    LocalCluster of ``workers`` single-threaded processes (default: all cores) on 127.0.0.1,
    closed on exit."""
    require_sweep_deps()
    from distributed import Client, LocalCluster

    if scheduler:
        with Client(scheduler, timeout=30) as client:
            yield client
        return
    n = workers or os.cpu_count() or 1
    with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None, silence_logs=40) as cluster, \
            Client(cluster) as client:
        yield client


def run_campaign(spec: CampaignSpec, out=None, *, scheduler: str | None = None,
                 workers: int | None = None, chunk: int | None = None, resume: bool = False,
                 progress: bool = True, checkpoint_s: float = 10.0, client=None) -> list:
    """Run every sample not already in ``out`` (when ``resume``) and return all rows sorted by
    sample; writes ``out`` (Parquet) when given. ``client``: an existing distributed Client
    (then ``scheduler``/``workers`` are not used)."""
    from marine_sim.campaign import results

    require_sweep_deps()
    done = results.read_rows(out, spec) if (resume and out and Path(out).exists()) else []
    have = {r["sample"] for r in done}
    todo = [i for i in range(spec.total) if i not in have]
    if not todo:
        return sorted(done, key=lambda r: r["sample"])
    if client is not None:
        return _run(client, spec, todo, done, out, chunk, progress, checkpoint_s)
    if scheduler is None:
        # the first sample here: compiles (or loads) the kernels once into the on-disk cache
        # that the LocalCluster's workers then load, instead of each compiling its own copy
        from marine_sim.campaign.batched import run_chunk

        done = done + run_chunk(spec, todo[:1])
        todo = todo[1:]
        if not todo:
            return _finish(spec, done, out)
    with client_for(scheduler, workers) as c:
        return _run(c, spec, todo, done, out, chunk, progress, checkpoint_s)


def _run(client, spec, todo, done, out, chunk, progress, checkpoint_s) -> list:
    from distributed import as_completed

    from marine_sim.campaign import results
    from marine_sim.campaign.batched import run_chunk

    n_workers = max(1, len(client.scheduler_info().get("workers", {})))
    size = chunk or max(1, min(20, math.ceil(len(todo) / (4 * n_workers))))
    spec_future = client.scatter(spec, broadcast=True)
    run_id = uuid.uuid4().hex[:8]      # keys unique per run: never another run's result
    futures = [client.submit(run_chunk, spec_future, part, pure=False,
                             key=f"sweep-{spec.digest}-{run_id}-{part[0]}")
               for part in chunks(todo, size)]
    rows = list(done)
    bar = _bar(len(todo) + len(done), len(done), progress)
    last = time.monotonic()
    try:
        for future in as_completed(futures):
            part = future.result()
            rows.extend(part)
            bar.update(len(part))
            if out and time.monotonic() - last > checkpoint_s:
                results.write_rows(out, spec, rows)
                last = time.monotonic()
    except KeyboardInterrupt:
        client.cancel(futures)
        if out:
            results.write_rows(out, spec, rows)
        raise CampaignInterrupted(sorted(rows, key=lambda r: r["sample"]), out) from None
    except BaseException:
        client.cancel(futures)
        if out:
            results.write_rows(out, spec, rows)
        raise
    finally:
        bar.close()
    return _finish(spec, rows, out)


def _finish(spec, rows, out) -> list:
    from marine_sim.campaign import results

    rows = sorted(rows, key=lambda r: r["sample"])
    if out:
        results.write_rows(out, spec, rows)
    return rows


def run_local(spec: CampaignSpec, indices=None, chunk: int = 0) -> list:
    """The rows of ``indices`` (default: all) in this process, no Dask: one sample after the
    other (``chunk`` 0, the reference), or ``chunk`` samples at a time through
    :func:`marine_sim.campaign.batched.run_chunk` (open-loop scenarios in the batch kernel,
    on every core). The rows are the same."""
    from marine_sim.campaign.batched import run_chunk
    from marine_sim.campaign.sample import run_sample

    indices = list(range(spec.total) if indices is None else indices)
    if chunk:
        return [row for part in chunks(indices, chunk) for row in run_chunk(spec, part)]
    return [run_sample(spec, i) for i in indices]


def _bar(total, initial, enabled):
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="sample", disable=not enabled,
                file=sys.stderr, smoothing=0.1, desc="sweep")
