"""``marine-sim sweep SPEC.yaml``: the campaign command (thin adapter over the package)."""
from __future__ import annotations

import sys
from pathlib import Path


def register(sub) -> None:
    p = sub.add_parser(
        "sweep", help="Monte Carlo / parameter sweep of a standard manoeuvre (Dask)",
        description="Run N samples of a scenario (turning circle, zig-zag, stopping, pull-out, "
                    "depth step, station keeping, command script) with vehicle parameters, "
                    "environment and initial state drawn as the spec says; write one Parquet "
                    "row per sample, print a summary (quantiles, mean ± std, standardized "
                    "regression coefficients) and optionally plots. Runs on a Dask "
                    "LocalCluster on 127.0.0.1 by default, or on an existing cluster.")
    p.add_argument("spec", help="campaign spec YAML (see docs/usage.md, 'Sweeps')")
    p.add_argument("--out", required=True,
                   help="results folder (a Parquet dataset: one part file per batch of rows, "
                        "appended as chunks finish)")
    p.add_argument("--scheduler", default=None, metavar="tcp://127.0.0.1:PORT",
                   help="an existing Dask scheduler on this machine's loopback (its workers "
                        "need marine_sim installed)")
    p.add_argument("--workers", type=int, default=None,
                   help="LocalCluster worker processes (default: all cores)")
    p.add_argument("--chunk", type=int, default=None,
                   help="samples per Dask task (default: about 4 tasks per worker, <= 20); "
                        "the results do not depend on it")
    p.add_argument("--resume", action="store_true",
                   help="keep the samples already in --out (same spec) and run the rest")
    p.add_argument("--summary", default=None,
                   help="also write the summary table to this text file")
    p.add_argument("--plots", default=None, metavar="DIR",
                   help="write histograms.png, sensitivity.png (and tracks.png) here")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.add_argument("--dashboard", nargs="?", const="127.0.0.1:8787", default=None,
                   metavar="127.0.0.1:PORT",
                   help="start the LocalCluster's Dask dashboard (default: none)")
    p.set_defaults(func=run)


def run(args) -> int:
    from marine_sim.campaign.execute import CampaignInterrupted, run_campaign
    from marine_sim.campaign.results import plot, summary_text
    from marine_sim.campaign.spec import load_spec
    from marine_sim.errors import MarineSimError

    if args.workers is not None and args.workers < 1:
        raise MarineSimError(f"--workers must be >= 1, got {args.workers}")
    if args.chunk is not None and args.chunk < 1:
        raise MarineSimError(f"--chunk must be >= 1, got {args.chunk}")
    spec = load_spec(args.spec)
    try:
        run = run_campaign(spec, args.out, scheduler=args.scheduler, workers=args.workers,
                           chunk=args.chunk, resume=args.resume, progress=not args.no_progress,
                           keep_rows=False, dashboard=args.dashboard)
    except CampaignInterrupted as exc:
        print(f"marine-sim sweep: {exc}", file=sys.stderr)
        return 130
    except KeyboardInterrupt:        # before the first chunk came back: nothing new on disk
        print("marine-sim sweep: interrupted while starting (nothing new written; --resume "
              "continues)", file=sys.stderr)
        return 130
    text = summary_text(spec, args.out)          # streamed from the folder
    print(text)
    if args.summary:
        Path(args.summary).write_text(text + "\n")
    if args.plots:
        for path in plot(spec, args.out, args.plots):
            print(f"wrote {path}", file=sys.stderr)
    print(f"wrote {args.out} ({run.samples} samples)", file=sys.stderr)
    return 0
