"""Campaign results: the Parquet file (one row per sample), the summary table and the plots.

Columns: ``sample`` (index), ``seed`` (the sample's own seed), one per drawn value (vehicle
key, ``env.*``, ``init.*``), one per metric, ``error`` ('' when the sample ran) and, for the
first ``trajectories`` samples, list columns track_t/north/east/depth. The file's metadata
holds the spec (JSON) and its digest, which ``--resume`` checks.
"""
from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np

from marine_sim.campaign.spec import CampaignSpec
from marine_sim.errors import MarineSimError

TRACKS = ("track_t", "track_north", "track_east", "track_depth")
QUANTILES = (0.05, 0.5, 0.95)


def columns(spec: CampaignSpec) -> list:
    drawn = [d.name for d in spec.draws] + [n for c in spec.correlated for n in c.names]
    return (["sample", "seed"] + drawn + list(spec.metrics) + ["error"]
            + (list(TRACKS) if spec.trajectories else []))


def to_table(spec: CampaignSpec, rows: list):
    import pyarrow as pa

    rows = sorted(rows, key=lambda r: r["sample"])
    arrays, fields = [], []
    for col in columns(spec):
        values = [r[col] for r in rows]
        if col in ("sample", "seed"):
            typ = pa.int64()
        elif col == "error":
            typ = pa.string()
        elif col in TRACKS:
            typ = pa.list_(pa.float64())
        else:
            typ = pa.float64()
        arrays.append(pa.array(values, type=typ))
        fields.append(pa.field(col, typ))
    meta = {"marine_sim.spec": json.dumps(spec.raw, default=str),
            "marine_sim.digest": spec.digest, "marine_sim.vehicle": spec.vehicle}
    return pa.Table.from_arrays(arrays, schema=pa.schema(fields, metadata=meta))


def write_rows(path, spec: CampaignSpec, rows: list) -> None:
    """Write atomically (a temporary file renamed over ``path``), so an interrupted write never
    leaves a broken file."""
    import pyarrow.parquet as pq

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    pq.write_table(to_table(spec, rows), tmp)
    os.replace(tmp, path)


def read_table(path):
    import pyarrow.parquet as pq

    try:
        return pq.read_table(path)
    except (OSError, ValueError) as exc:
        raise MarineSimError(f"{path}: cannot read the results ({exc})") from None


def read_rows(path, spec: CampaignSpec) -> list:
    """The rows of a results file written for this spec (MarineSimError when another spec or
    vehicle wrote it: resuming would mix two campaigns)."""
    table = read_table(path)
    meta = table.schema.metadata or {}
    digest = meta.get(b"marine_sim.digest", b"").decode()
    if digest != spec.digest:
        raise MarineSimError(f"{path} was written by another campaign (spec digest {digest or '?'}"
                             f", this spec {spec.digest}); --resume needs the same spec and "
                             "vehicle file, or write to a new --out")
    return table.to_pylist()


def metric_matrix(rows: list, names) -> np.ndarray:
    return np.array([[float(r[n]) for n in names] for r in rows], dtype=float).reshape(
        len(rows), len(names))


def varying(spec: CampaignSpec) -> list:
    """The drawn columns that vary (the candidates for sensitivity)."""
    out = [d.name for d in spec.draws if d.varies]
    for c in spec.correlated:
        out += [n for n, row in zip(c.names, c.covariance) if row[c.names.index(n)] > 0]
    return out


def standardized_regression(x: np.ndarray, y: np.ndarray) -> tuple:
    """(SRC per column of x, R^2) of the linear fit y ~ x on standardised variables: SRC_j =
    b_j std(x_j) / std(y); with R^2 near 1 the SRC^2 share the variance of y (Saltelli)."""
    ok = np.all(np.isfinite(x), axis=1) & np.isfinite(y)
    x, y = x[ok], y[ok]
    if y.size <= x.shape[1] + 1 or np.std(y) <= 1e-12 * max(1.0, float(np.abs(y).max())):
        return np.full(x.shape[1], math.nan), math.nan
    xs = (x - x.mean(0)) / np.where(x.std(0) > 0, x.std(0), 1.0)
    ys = (y - y.mean()) / y.std()
    coef, *_ = np.linalg.lstsq(np.column_stack([np.ones(len(ys)), xs]), ys, rcond=None)
    resid = ys - np.column_stack([np.ones(len(ys)), xs]) @ coef
    return coef[1:], 1.0 - float(resid @ resid) / float(ys @ ys)


def summary(spec: CampaignSpec, rows: list) -> dict:
    """Per metric: n (finite), mean, std, quantiles, and per varying parameter its SRC."""
    params = varying(spec)
    xmat = metric_matrix(rows, params)
    out = {}
    for m in spec.metrics:
        y = metric_matrix(rows, [m])[:, 0]
        fin = y[np.isfinite(y)]
        src, r2 = standardized_regression(xmat, y) if params else ([], math.nan)
        out[m] = {"n": int(fin.size),
                  "mean": float(fin.mean()) if fin.size else math.nan,
                  "std": float(fin.std(ddof=1)) if fin.size > 1 else math.nan,
                  **{f"q{int(q * 100):02d}": float(np.quantile(fin, q)) if fin.size else math.nan
                     for q in QUANTILES},
                  "src": dict(zip(params, (float(s) for s in src))), "r2": r2}
    return out


def summary_text(spec: CampaignSpec, rows: list) -> str:
    s = summary(spec, rows)
    failed = sum(1 for r in rows if r["error"])
    lines = [f"{len(rows)} samples ({failed} failed) of {spec.scenario['type']} on "
             f"{Path(spec.vehicle).stem}, seed {spec.seed}",
             f"{'metric':24s}{'n':>6s}{'mean':>12s}{'± std':>11s}{'q05':>12s}{'q50':>12s}"
             f"{'q95':>12s}"]
    for m, v in s.items():
        lines.append(f"{m:24s}{v['n']:6d}{v['mean']:12.5g}{v['std']:11.3g}{v['q05']:12.5g}"
                     f"{v['q50']:12.5g}{v['q95']:12.5g}")
    params = varying(spec)
    if params:
        lines += ["", "sensitivity: standardized regression coefficients (SRC; R^2 of the "
                  "linear fit: near 1, SRC^2 is each parameter's share of the variance)",
                  f"{'metric':24s}" + "".join(f"{p[:18]:>19s}" for p in params) + f"{'R^2':>7s}"]
        for m, v in s.items():
            lines.append(f"{m:24s}" + "".join(f"{v['src'][p]:19.3f}" for p in params)
                         + f"{v['r2']:7.3f}")
    errors = sorted({r["error"] for r in rows if r["error"]})
    lines += [f"failed: {e}" for e in errors[:5]]
    return "\n".join(lines)


def plot(spec: CampaignSpec, rows: list, folder) -> list:
    """histograms.png (one panel per metric), sensitivity.png (each metric vs its most
    influential parameter) and, with trajectories, tracks.png. Returns the paths."""
    from marine_sim.plotting import pyplot

    plt = pyplot()
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    metrics = [m for m in spec.metrics if not m.startswith("final_")] or list(spec.metrics)
    paths = []
    s = summary(spec, rows)
    cols = min(3, len(metrics))
    nrow = math.ceil(len(metrics) / cols)
    for name, draw_panel in (("histograms", _hist_panel), ("sensitivity", _scatter_panel)):
        if name == "sensitivity" and not varying(spec):
            continue
        fig, axes = plt.subplots(nrow, cols, figsize=(4 * cols, 3 * nrow), squeeze=False)
        for ax, m in zip(axes.flat, metrics):
            draw_panel(ax, m, rows, s[m])
        for ax in list(axes.flat)[len(metrics):]:
            ax.set_visible(False)
        fig.tight_layout()
        paths.append(folder / f"{name}.png")
        fig.savefig(paths[-1], dpi=90)
        plt.close(fig)
    tracks = [r for r in rows if spec.trajectories and r.get("track_t")]
    if tracks:
        fig, ax = plt.subplots(figsize=(5, 5))
        for r in tracks:
            ax.plot(r["track_east"], r["track_north"], lw=0.8)
        ax.set(xlabel="east [m]", ylabel="north [m]", aspect="equal",
               title=f"{len(tracks)} tracks")
        paths.append(folder / "tracks.png")
        fig.savefig(paths[-1], dpi=90)
        plt.close(fig)
    return paths


def _hist_panel(ax, m, rows, stats):
    y = metric_matrix(rows, [m])[:, 0]
    ax.hist(y[np.isfinite(y)], bins=30)
    ax.set(xlabel=m, ylabel="samples", title=f"{stats['mean']:.4g} ± {stats['std']:.2g}")


def _scatter_panel(ax, m, rows, stats):
    if not stats["src"]:
        return
    p = max(stats["src"], key=lambda k: abs(stats["src"][k]) if math.isfinite(
        stats["src"][k]) else -1)
    ax.plot(metric_matrix(rows, [p])[:, 0], metric_matrix(rows, [m])[:, 0], ".", ms=3)
    ax.set(xlabel=p, ylabel=m, title=f"SRC {stats['src'][p]:.2f}")
