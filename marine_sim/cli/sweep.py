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
    p.add_argument("--out", required=True, help="results Parquet file")
    p.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                   help="an existing Dask scheduler (its workers need marine_sim installed)")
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
        rows = run_campaign(spec, args.out, scheduler=args.scheduler, workers=args.workers,
                            chunk=args.chunk, resume=args.resume,
                            progress=not args.no_progress)
    except CampaignInterrupted as exc:
        print(f"marine-sim sweep: {exc}", file=sys.stderr)
        return 130
    text = summary_text(spec, rows)
    print(text)
    if args.summary:
        Path(args.summary).write_text(text + "\n")
    if args.plots:
        for path in plot(spec, rows, args.plots):
            print(f"wrote {path}", file=sys.stderr)
    print(f"wrote {args.out} ({len(rows)} samples)", file=sys.stderr)
    return 0
