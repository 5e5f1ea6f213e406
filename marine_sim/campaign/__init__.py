"""Campaigns: Monte Carlo and parameter sweeps of standard manoeuvres, run on Dask distributed.

Python API::

    from marine_sim.campaign import load_spec, run_campaign, summary_text
    spec = load_spec("turning.yaml")
    rows = run_campaign(spec, "results.parquet", workers=2)   # LocalCluster on 127.0.0.1
    print(summary_text(spec, rows))

The command line is ``marine-sim sweep SPEC.yaml --out results.parquet`` (docs/usage.md, "Sweeps").
"""
from marine_sim.campaign.spec import CampaignSpec, SpecError, load_spec, parse_spec  # noqa: F401


def run_campaign(spec, out=None, **kwargs):
    """See :func:`marine_sim.campaign.execute.run_campaign` (imports Dask on first use)."""
    from marine_sim.campaign.execute import run_campaign as run

    return run(spec, out, **kwargs)


def summary_text(spec, rows) -> str:
    from marine_sim.campaign.results import summary_text as text

    return text(spec, rows)
