"""Campaign throughput: samples/s of a 60 s URIS turning circle in one process (the baseline,
no Dask, one sample after the other; and all samples in the per-vehicle batch kernel) and on a
LocalCluster of 2 worker processes (each chunk in the batch kernel on one thread), plus the
Dask costs behind a model of larger clusters: the scheduler's round trip per task (no-op
tasks) and the result size per sample.

    .venv/bin/python bench/bench_sweep.py [--samples 40] [--workers 2]
"""
from __future__ import annotations

import argparse
import pickle
import time

from marine_sim.campaign.execute import client_for, run_campaign, run_local
from marine_sim.cli.bench import machine_line
from marine_sim.campaign.spec import parse_spec

SPEC = {"vehicle": "uris", "seed": 1, "integration_step": 0.001, "dt": 0.1,
        "parameters": {"damping.linear[5]": {"dist": "normal", "std": 0.2},
                       "added_mass[0]": {"dist": "uniform", "low": 4.5, "high": 6.0}},
        "initial": {"u": 0.5},
        "scenario": {"type": "turning_circle", "duration": 60.0, "approach_time": 5.0,
                     "approach": {"wrench": [8.0, 0, 0, 0, 0, 0]},
                     "steer": {"wrench": [0, 0, 0, 0, 0, 1.0]}}}


def _same(a, b) -> bool:
    """Row lists equal, nan matching nan."""
    def key(rows):
        return [{k: "nan" if isinstance(v, float) and v != v else v for k, v in r.items()}
                for r in rows]
    return key(a) == key(b)


def _noop(i):
    return i


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=40)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    print(machine_line())
    spec = parse_spec(dict(SPEC, samples=args.samples), "bench")
    run_local(spec, [0])                                     # JIT / cache load, not timed
    run_local(spec, [0, 1], chunk=2)
    t0 = time.perf_counter()
    rows = run_local(spec)
    one = args.samples / (time.perf_counter() - t0)
    t0 = time.perf_counter()
    assert run_local(spec, chunk=args.samples) == rows
    batched = args.samples / (time.perf_counter() - t0)
    row_bytes = len(pickle.dumps(rows[0]))
    with client_for(workers=args.workers) as client:
        client.run(lambda: run_local(spec, [0], chunk=1))    # each worker loads its JIT cache
        t0 = time.perf_counter()
        rows2 = run_campaign(spec, client=client, progress=False)
        cluster = args.samples / (time.perf_counter() - t0)
        assert _same(rows2, rows)
        n_noop = 2000
        t0 = time.perf_counter()
        client.gather(client.map(_noop, range(n_noop), pure=False))
        per_task = (time.perf_counter() - t0) / n_noop
    print(f"60 s URIS turning circle (60,000 RK4 steps + 600 control steps per sample), "
          f"{args.samples} samples")
    print(f"  one process, no Dask:            {one:8.2f} samples/s (one sample after the other)")
    print(f"  one process, batch kernel:       {batched:8.2f} samples/s  (x {batched / one:.2f}; "
          f"all {args.samples} in one per-vehicle batch, numba threads on every core)")
    print(f"  LocalCluster({args.workers} workers):          {cluster:8.2f} samples/s  "
          f"(x {cluster / one:.2f})")
    print(f"  scheduler round trip per task:   {per_task * 1e3:8.3f} ms (no-op tasks, "
          f"{n_noop} mapped)")
    print(f"  result per sample:               {row_bytes:8d} bytes pickled")
    per_worker = one
    for workers in (10, 100, 1000):
        chunk = 20
        compute = workers * per_worker
        sched = chunk / per_task
        print(f"  model, {workers:4d} workers, chunk {chunk}: min({compute:9.0f} compute, "
              f"{sched:9.0f} scheduler) = {min(compute, sched):9.0f} samples/s")


if __name__ == "__main__":
    main()
