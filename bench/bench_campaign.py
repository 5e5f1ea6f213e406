"""Campaigns at scale: client memory and write time per part of a 10^6-sample campaign beside
N = 10^4 (each N in a fresh client process, a LocalCluster of --workers), the scheduler's
round trip per task and the chunk size it implies, and every scenario's end-to-end
vehicle-steps/s in the batch kernel beside the bare kernel stepping the same vehicles.

    .venv/bin/python bench/bench_campaign.py [--samples 1000000] [--small 10000] [--workers 2]
    .venv/bin/python bench/bench_campaign.py --quick      # 10^5 beside 10^4, shorter scenarios

The cheap scenario: a 0.2 s URIS command script (2 control steps of 0.1 s, 4 RK4 steps of
0.05 s each; a drawn initial surge speed and current, no vehicle-file draw, so each worker
parses the vehicle once), so the per-sample cost is the campaign's own (draws, simulator
set-up, rows, Parquet), not the physics.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CHEAP = {"vehicle": "uris", "seed": 3, "integration_step": 0.05, "dt": 0.1,
         "initial": {"u": {"dist": "uniform", "low": 0.0, "high": 0.5}},
         "environment": {"current": [{"dist": "normal", "mean": 0.0, "std": 0.05}, 0, 0]},
         "scenario": {"type": "command_script", "duration": 0.2,
                      "steps": [{"t": 0, "wrench": [10, 0, 0, 0, 0, 0]}]},
         "metrics": ["final_u", "final_x", "max_speed"]}

_W = {"wrench": [8.0, 0, 0, 0, 0, 0]}
_STEER = {"wrench": [0, 0, 0, 0, 0, 1.0]}
SCENARIOS = {
    "turning_circle": {"type": "turning_circle", "approach_time": 5.0, "approach": _W,
                       "steer": _STEER},
    "zigzag": {"type": "zigzag", "approach_time": 5.0, "approach": _W, "steer": _STEER,
               "rudder_deg": 20.0, "heading_deg": 20.0},
    "depth_step": {"type": "depth_step", "step": 1.0, "step_time": 2.0, "kp": 60.0,
                   "ki": 2.0, "kd": 40.0, "heave": {"wrench": [0, 0, 1, 0, 0, 0]}},
    "station_keeping": {"type": "station_keeping", "kp": 20.0, "kd": 30.0, "kp_yaw": 5.0,
                        "kd_yaw": 3.0, "kp_depth": 40.0, "kd_depth": 30.0},
}


def rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def one(n: int, workers: int, chunk: int | None) -> dict:
    """A campaign of n cheap samples in this (fresh) process: peak RSS, parts, write times."""
    from marine_sim.campaign.execute import run_campaign
    from marine_sim.campaign.spec import parse_spec
    from marine_sim.campaign.results import summary_text

    spec = parse_spec(dict(CHEAP, samples=n), "bench")
    before = rss_mb()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "r.parquet"
        t0 = time.perf_counter()
        run = run_campaign(spec, out, workers=workers, chunk=chunk, progress=False,
                           keep_rows=False)
        wall = time.perf_counter() - t0
        after_run = rss_mb()
        t0 = time.perf_counter()
        text = summary_text(spec, out)
        summary_s = time.perf_counter() - t0
        size = sum(p.stat().st_size for p in out.iterdir())
    return {"n": n, "wall_s": wall, "rss_before_mb": before, "rss_run_mb": after_run,
            "rss_summary_mb": rss_mb(), "summary_s": summary_s, "parts": len(run.write_s),
            "write_s": run.write_s, "chunk": run.chunk, "bytes": size,
            "summary_rows": text.splitlines()[0]}


def _noop(i):
    return i


def round_trip(workers: int, n_tasks: int = 2000) -> float:
    """Seconds per task of no-op tasks through the scheduler (submit, run, result)."""
    from marine_sim.campaign.execute import client_for

    with client_for(workers=workers) as client:
        client.gather(client.map(_noop, range(50), pure=False))
        t0 = time.perf_counter()
        client.gather(client.map(_noop, range(n_tasks), pure=False))
        return (time.perf_counter() - t0) / n_tasks


def per_sample_s(samples: int = 400) -> float:
    """Seconds per cheap sample in one process, one thread (the chunk's compute)."""
    import numba

    from marine_sim.campaign.batched import run_chunk
    from marine_sim.campaign.spec import parse_spec

    numba.set_num_threads(1)
    spec = parse_spec(dict(CHEAP, samples=samples), "bench")
    run_chunk(spec, [0, 1])
    t0 = time.perf_counter()
    for start in range(0, samples, 20):
        run_chunk(spec, range(start, min(samples, start + 20)))
    return (time.perf_counter() - t0) / samples


def kernel_vs_scenarios(duration: float, chunk: int, repeats: int) -> list:
    """(scenario, end-to-end vehicle-steps/s, bare kernel vehicle-steps/s) on one thread:
    run_chunk of `chunk` samples beside rk4_steps_batch_params stepping the same packed
    vehicles for the same control steps with a fixed input. Best of `repeats`."""
    import numba
    import numpy as np

    from marine_sim.campaign.batched import run_chunk
    from marine_sim.campaign.sample import start
    from marine_sim.campaign.spec import parse_spec
    from marine_sim.core.batch import pack_batch, rk4_steps_batch_params

    numba.set_num_threads(1)
    out = []
    for name, sc in SCENARIOS.items():
        raw = {"vehicle": "uris", "samples": chunk, "seed": 1, "integration_step": 0.001,
               "dt": 0.1, "initial": {"u": 0.5},
               "parameters": {"damping.linear[5]": {"dist": "normal", "std": 0.2}},
               "scenario": dict(sc, duration=duration)}
        spec = parse_spec(raw, "bench")
        run_chunk(spec, [0, 1])
        n_ctrl = int(round(duration / spec.dt))
        sub = max(1, math.ceil(spec.dt / spec.integration_step - 1e-9))
        steps = chunk * n_ctrl * sub
        best_e2e, best_kernel = 0.0, 0.0
        for _ in range(repeats):
            t0 = time.perf_counter()
            rows = run_chunk(spec, range(chunk))
            best_e2e = max(best_e2e, steps / (time.perf_counter() - t0))
            assert all(r["error"] == "" for r in rows), rows[0]["error"]
            sims = [start(spec, i)[1] for i in range(chunk)]
            args = pack_batch([s.vehicle for s in sims], [s.environment for s in sims])
            xs = np.ascontiguousarray([s.state_vector for s in sims])
            us = np.zeros((chunk, sims[0].input_vector.size))
            us[:, 0] = 8.0
            ok = np.ones(chunk, dtype=np.bool_)
            t0 = time.perf_counter()
            for _i in range(n_ctrl):
                rk4_steps_batch_params(xs, us, *args, spec.dt / sub, sub, ok)
            best_kernel = max(best_kernel, steps / (time.perf_counter() - t0))
        out.append((name, best_e2e, best_kernel))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=1_000_000)
    ap.add_argument("--small", type=int, default=10_000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--chunk", type=int, default=None)
    ap.add_argument("--quick", action="store_true", help="10^5 beside 10^4; 20 s scenarios")
    ap.add_argument("--only-scale", action="store_true", help="skip the scenario section")
    ap.add_argument("--only-scenarios", action="store_true", help="only the scenario section")
    ap.add_argument("--one", type=int, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one is not None:
        print(json.dumps(one(args.one, args.workers, args.chunk)))
        return
    from marine_sim.cli.bench import machine_line

    print(machine_line())
    big = 100_000 if args.quick else args.samples
    if not args.only_scenarios:
        scale(args, big)
    if not args.only_scale:
        scenarios(args)


def scale(args, big: int) -> None:
    o = round_trip(args.workers)
    s1 = per_sample_s()
    print(f"scheduler round trip per task: {o * 1e3:8.2f} ms (2,000 no-op tasks, "
          f"LocalCluster({args.workers}))")
    print(f"cheap sample, one thread:      {s1 * 1e3:8.3f} ms (chunks of 20 in the batch "
          "kernel, draws + vehicle build + rows)")
    for share in (0.10, 0.02):
        print(f"  chunk for round trip <= {share:.0%} of a task: c >= o / ({share:g} s1) = "
              f"{math.ceil(o / (share * s1))} samples")
    print(f"cheap campaign (0.2 s URIS command script, 3 metrics), LocalCluster("
          f"{args.workers} workers), each N in a fresh client process:")
    print(f"{'N':>9s} {'wall s':>8s} {'samples/s':>10s} {'chunk':>6s} {'client RSS MB: start':>21s}"
          f" {'peak run':>9s} {'peak +summary':>14s} {'parts':>6s} {'write/part ms p50':>18s}"
          f" {'max':>7s} {'MB on disk':>10s} {'summary s':>10s}")
    for n in (args.small, big):
        cmd = [sys.executable, __file__, "--one", str(n), "--workers", str(args.workers)]
        if args.chunk:
            cmd += ["--chunk", str(args.chunk)]
        res = json.loads(subprocess.run(cmd, capture_output=True, text=True, check=True,
                                        env=dict(os.environ)).stdout.splitlines()[-1])
        w = res["write_s"]
        print(f"{n:9d} {res['wall_s']:8.1f} {n / res['wall_s']:10.0f} {res['chunk']:6d} "
              f"{res['rss_before_mb']:21.0f} {res['rss_run_mb']:9.0f} "
              f"{res['rss_summary_mb']:14.0f} {res['parts']:6d} "
              f"{statistics.median(w) * 1e3:18.1f} {max(w) * 1e3:7.1f} "
              f"{res['bytes'] / 1e6:10.1f} {res['summary_s']:10.2f}")


def scenarios(args) -> None:
    duration = 20.0 if args.quick else 60.0
    print(f"scenarios in the batch kernel, one thread, chunk of 20, {duration:g} s each "
          f"(dt 0.1 s, RK4 step 1 ms): vehicle-steps/s end to end (draws, build, controller, "
          "metrics, rows) beside the bare kernel stepping the same 20 vehicles:")
    for name, e2e, kernel in kernel_vs_scenarios(duration, 20, 2 if args.quick else 3):
        print(f"  {name:16s} {e2e:12.0f} end to end  {kernel:12.0f} kernel  = "
              f"{e2e / kernel:6.1%}")


if __name__ == "__main__":
    main()
