"""Campaign results: the Parquet dataset (one row per sample), the summary table and the plots.

The results are a Parquet *dataset*: the ``--out`` folder holds part files
``part-NNNNNN.parquet``, each the rows that arrived since the previous part (arrival order:
sort by ``sample``); ``pyarrow.parquet.read_table(folder)`` or ``pandas.read_parquet(folder)``
read it whole. A part is written to a hidden temporary file and renamed, so the folder never
holds a broken part and what is on disk is every row up to the last part written: ``--resume``
reads it. The client holds only the rows not yet written (at most ``flush_rows``), never the
whole table.

Columns: ``sample`` (index), ``seed`` (the sample's own seed), one per drawn value (vehicle
key, ``env.*``, ``init.*``), one per metric, ``error`` ('' when the sample ran) and, for the
first ``trajectories`` samples, list columns track_t [s], track_north, track_east,
track_depth [m] (NED) and track_yaw [rad]. Each part's metadata holds the spec (JSON) and its
digest, which ``--resume`` checks.

The summary streams over the parts: n, mean, std and the SRC fit from running moments
(memory independent of N), the quantiles from one metric column at a time (8 bytes a sample).
"""
from __future__ import annotations

import collections
import json
import math
import os
import time
from pathlib import Path

import numpy as np

from marine_sim.campaign.spec import CampaignSpec
from marine_sim.errors import MarineSimError

TRACKS = ("track_t", "track_north", "track_east", "track_depth", "track_yaw")
QUANTILES = (0.05, 0.5, 0.95)
PART = "part-{:06d}.parquet"
SCATTER_POINTS = 20000       # points drawn per sensitivity panel (every k-th sample beyond)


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


def parts(path) -> list:
    """The part files of a results dataset (a single Parquet file is its own part)."""
    path = Path(path)
    if path.is_file():
        return [path]
    if path.is_dir():
        return sorted(path.glob("part-*.parquet"))
    return []


def prepare(path, fresh: bool) -> int:
    """Make ``path`` a results folder; ``fresh``: remove its parts first (a new campaign).
    A single results file there (written by ``write_table``) becomes the folder's first part.
    Returns the next part number."""
    path = Path(path)
    if path.is_file():
        if fresh:
            path.unlink()
        else:
            moved = path.with_name(f".{path.name}.moving")
            os.replace(path, moved)
            path.mkdir()
            os.replace(moved, path / PART.format(0))
    path.mkdir(parents=True, exist_ok=True)
    if fresh:
        for old in list(path.glob("part-*.parquet")) + list(path.glob(".part-*.tmp")):
            old.unlink()
    numbers = [int(p.name[5:11]) for p in parts(path) if p.name[5:11].isdigit()]
    return max(numbers, default=-1) + 1


class ResultsWriter:
    """Appends rows to a results folder as chunks arrive: buffered, written as one part when
    ``flush_rows`` rows wait or ``flush_s`` seconds have passed since the last part, and at
    :meth:`flush`. ``write_s``: seconds each part took to write (the last 1000), ``written``:
    rows on disk from this writer."""

    def __init__(self, path, spec: CampaignSpec, *, fresh: bool, flush_rows: int = 10000,
                 flush_s: float = 10.0):
        self.path, self.spec = Path(path), spec
        self.flush_rows, self.flush_s = max(1, int(flush_rows)), flush_s
        self._next = prepare(self.path, fresh)
        self._buf: list = []          # pyarrow Tables not yet written
        self._waiting = 0             # their rows
        self._last = time.monotonic()
        self.written = 0
        self.write_s: collections.deque = collections.deque(maxlen=1000)

    def add(self, rows) -> None:
        """Buffer ``rows``: a list of row dicts, or a pyarrow Table of :func:`to_table`'s
        columns (what a campaign's chunk returns: no Python object per row here)."""
        table = rows if hasattr(rows, "num_rows") else to_table(self.spec, list(rows))
        self._buf.append(table)
        self._waiting += table.num_rows
        if self._waiting >= self.flush_rows or time.monotonic() - self._last >= self.flush_s:
            self.flush()

    def flush(self) -> None:
        if not self._waiting:
            self._buf = []
            return
        import pyarrow as pa
        import pyarrow.parquet as pq

        t0 = time.perf_counter()
        name = PART.format(self._next)
        tmp = self.path / f".{name}.tmp"
        table = pa.concat_tables(self._buf)
        pq.write_table(table.sort_by("sample"), tmp)
        os.replace(tmp, self.path / name)
        self.write_s.append(time.perf_counter() - t0)
        self._next += 1
        self.written += self._waiting
        self._buf, self._waiting = [], 0
        self._last = time.monotonic()


def write_rows(path, spec: CampaignSpec, rows: list) -> None:
    """Replace the results at ``path`` by ``rows`` (one part)."""
    writer = ResultsWriter(path, spec, fresh=True)
    writer.add(rows)
    writer.flush()


def _check(path, spec: CampaignSpec, files) -> None:
    """MarineSimError when a part was written by another spec or vehicle (resuming would mix
    two campaigns) or cannot be read."""
    import pyarrow.parquet as pq

    for part in files:
        try:
            meta = pq.read_schema(part).metadata or {}
        except (OSError, ValueError) as exc:
            raise MarineSimError(f"{part}: cannot read the results ({exc})") from None
        digest = meta.get(b"marine_sim.digest", b"").decode()
        if digest != spec.digest:
            raise MarineSimError(f"{path} was written by another campaign (spec digest "
                                 f"{digest or '?'}, this spec {spec.digest}); --resume needs "
                                 "the same spec and vehicle file, or write to a new --out")


def read_table(path, columns=None):
    import pyarrow as pa
    import pyarrow.parquet as pq

    files = parts(path)
    try:
        tables = [pq.read_table(p, columns=columns) for p in files]
    except (OSError, ValueError) as exc:
        raise MarineSimError(f"{path}: cannot read the results ({exc})") from None
    if not tables:
        raise MarineSimError(f"{path}: no results there")
    return pa.concat_tables(tables)


def read_rows(path, spec: CampaignSpec) -> list:
    """Every row of a results folder written for this spec, sorted by sample (the whole table
    in memory: for small campaigns and tests; the summary and plots stream)."""
    _check(path, spec, parts(path))
    return sorted(read_table(path).to_pylist(), key=lambda r: r["sample"])


def done_samples(path, spec: CampaignSpec) -> np.ndarray:
    """(spec.total,) bool: the samples already on disk at ``path`` (none when absent); reads
    only the ``sample`` column (MarineSimError when another campaign wrote it)."""
    import pyarrow.parquet as pq

    done = np.zeros(spec.total, dtype=bool)
    files = parts(path)
    _check(path, spec, files)
    for part in files:
        idx = pq.read_table(part, columns=["sample"]).column(0).to_numpy()
        done[idx[(idx >= 0) & (idx < spec.total)]] = True
    return done


def _batches(spec: CampaignSpec, source, cols):
    """pyarrow Tables of ``cols`` from a list of rows or a results folder, a part (or 64 k
    rows) at a time."""
    import pyarrow.parquet as pq

    if isinstance(source, (str, os.PathLike)):
        for part in parts(source):
            for batch in pq.ParquetFile(part).iter_batches(batch_size=65536, columns=cols):
                yield batch
    else:
        if source:
            yield from to_table(spec, source).select(cols).to_batches()


def column(spec: CampaignSpec, source, name) -> np.ndarray:
    """One numeric column of every row, in storage order (8 bytes a sample)."""
    out = [b.column(0).to_numpy(zero_copy_only=False).astype(float)
           for b in _batches(spec, source, [name])]
    return np.concatenate(out) if out else np.zeros(0)


def varying(spec: CampaignSpec) -> list:
    """The drawn columns that vary (the candidates for sensitivity)."""
    out = [d.name for d in spec.draws if d.varies]
    for c in spec.correlated:
        out += [n for n, row in zip(c.names, c.covariance) if row[c.names.index(n)] > 0]
    return out


class Moments:
    """Count, mean and centred cross-product matrix of k-vectors, merged a batch at a time by
    the pairwise update of Chan, Golub & LeVeque ("Updating formulae and a pairwise algorithm
    for computing sample variances", 1979): no cancellation from large means, memory O(k^2)."""

    def __init__(self, k: int):
        self.n, self.mean, self.m2 = 0, np.zeros(k), np.zeros((k, k))
        self.peak = 0.0                               # max |value| of the last column

    def add(self, x: np.ndarray) -> None:
        if not len(x):
            return
        nb, mb = len(x), x.mean(0)
        d = x - mb
        n = self.n + nb
        delta = mb - self.mean
        self.m2 = self.m2 + d.T @ d + np.outer(delta, delta) * (self.n * nb / n)
        self.mean = self.mean + delta * (nb / n)
        self.n = n
        self.peak = max(self.peak, float(np.abs(x[:, -1]).max()))


def standardized_regression(acc: Moments) -> tuple:
    """(SRC per column of x, R^2) of the linear fit y ~ x on standardised variables from the
    moments of the rows (x..., y): SRC_j = b_j std(x_j) / std(y); with R^2 near 1 the SRC^2
    share the variance of y (Saltelli). nan where too few rows or y does not vary."""
    k = acc.mean.size - 1
    if acc.n <= k + 1:
        return np.full(k, math.nan), math.nan
    cov = acc.m2 / acc.n
    sy = math.sqrt(max(cov[k, k], 0.0))
    if sy <= 1e-12 * max(1.0, acc.peak):
        return np.full(k, math.nan), math.nan
    sx = np.sqrt(np.clip(np.diag(cov)[:k], 0.0, None))
    scale = np.where(sx > 0, sx, 1.0)
    rxx = cov[:k, :k] / np.outer(scale, scale)
    rxy = cov[:k, k] / (scale * sy)
    coef, *_ = np.linalg.lstsq(rxx, rxy, rcond=None)
    return coef, float(coef @ rxy)


def summary(spec: CampaignSpec, source) -> dict:
    """Per metric: n (finite), mean, std, quantiles, and per varying parameter its SRC; and
    under "" the row count, the failed count and the first distinct errors. ``source``: a
    list of rows or a results folder (streamed a batch at a time)."""
    params = varying(spec)
    k = len(params)
    single = {m: Moments(1) for m in spec.metrics}
    joint = {m: Moments(k + 1) for m in spec.metrics}
    rows, failed, errors = 0, 0, set()
    for batch in _batches(spec, source, params + list(spec.metrics) + ["error"]):
        data = {name: batch.column(i).to_numpy(zero_copy_only=False)
                for i, name in enumerate(batch.schema.names)}
        err = data["error"]
        rows += len(err)
        bad = err != ""
        failed += int(bad.sum())
        if len(errors) < 1000:
            errors.update(str(e) for e in np.unique(err[bad]))
        x = np.column_stack([data[p].astype(float) for p in params]) if k else \
            np.zeros((len(err), 0))
        x_ok = np.all(np.isfinite(x), axis=1)
        for m in spec.metrics:
            y = data[m].astype(float)
            fin = np.isfinite(y)
            single[m].add(y[fin, None])
            if k:
                ok = fin & x_ok
                joint[m].add(np.column_stack([x[ok], y[ok]]))
    out = {"": {"rows": rows, "failed": failed, "errors": sorted(errors)}}
    for m in spec.metrics:
        acc = single[m]
        values = column(spec, source, m)
        fin = values[np.isfinite(values)]
        src, r2 = standardized_regression(joint[m]) if k else ([], math.nan)
        out[m] = {"n": acc.n,
                  "mean": float(acc.mean[0]) if acc.n else math.nan,
                  "std": math.sqrt(acc.m2[0, 0] / (acc.n - 1)) if acc.n > 1 else math.nan,
                  **{f"q{int(q * 100):02d}": float(np.quantile(fin, q)) if fin.size else math.nan
                     for q in QUANTILES},
                  "src": dict(zip(params, (float(v) for v in src))), "r2": r2}
    return out


def summary_text(spec: CampaignSpec, source) -> str:
    """The summary table of a list of rows or a results folder; columns widen to the longest
    metric and parameter names."""
    s = summary(spec, source)
    head = s.pop("")
    stats = [f"{spec.scenario['type']} on {Path(spec.vehicle).stem}, seed {spec.seed}"]
    stats.append(f"control step dt {spec.dt:g} s, RK4 step {spec.integration_step:g} s")
    w = max([6] + [len(m) for m in s]) + 2
    lines = [f"{head['rows']} samples ({head['failed']} failed) of " + ", ".join(stats),
             f"{'metric':{w}s}{'n':>8s}{'mean':>12s}{'± std':>11s}{'q05':>12s}{'q50':>12s}"
             f"{'q95':>12s}"]
    for m, v in s.items():
        lines.append(f"{m:{w}s}{v['n']:8d}{v['mean']:12.5g}{v['std']:11.3g}{v['q05']:12.5g}"
                     f"{v['q50']:12.5g}{v['q95']:12.5g}")
    params = varying(spec)
    if params:
        pw = max([9] + [len(p) for p in params]) + 2
        lines += ["", "sensitivity: standardized regression coefficients (SRC; R^2 of the "
                  "linear fit: near 1, SRC^2 is each parameter's share of the variance)",
                  f"{'metric':{w}s}" + "".join(f"{p:>{pw}s}" for p in params) + f"{'R^2':>7s}"]
        for m, v in s.items():
            lines.append(f"{m:{w}s}" + "".join(f"{v['src'][p]:{pw}.3f}" for p in params)
                         + f"{v['r2']:7.3f}")
    lines += [f"failed: {e}" for e in head["errors"][:5]]
    return "\n".join(lines)


def label(name: str) -> str:
    """An axis label: the column name and its unit."""
    from marine_sim.campaign.scenarios import unit_of

    return f"{name} [{unit_of(name)}]"


def plot(spec: CampaignSpec, source, folder) -> list:
    """histograms.png (one panel per metric), sensitivity.png (each metric against its most
    influential parameter; at most SCATTER_POINTS points, every k-th sample) and, with
    trajectories, tracks.png (turning circles: the execute point, the advance and transfer
    at 90 deg and the tactical diameter at 180 deg of heading change marked). ``source``: rows
    or a results folder (read a column at a time). Returns the paths."""
    from marine_sim.plotting import pyplot

    plt = pyplot()
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    metrics = [m for m in spec.metrics if not m.startswith("final_")] or list(spec.metrics)
    paths = []
    s = summary(spec, source)
    cols = min(3, len(metrics))
    nrow = math.ceil(len(metrics) / cols)
    for name, draw_panel in (("histograms", _hist_panel), ("sensitivity", _scatter_panel)):
        if name == "sensitivity" and not varying(spec):
            continue
        fig, axes = plt.subplots(nrow, cols, figsize=(4 * cols, 3 * nrow), squeeze=False)
        for ax, m in zip(axes.flat, metrics):
            draw_panel(ax, m, spec, source, s[m])
        for ax in list(axes.flat)[len(metrics):]:
            ax.set_visible(False)
        fig.tight_layout()
        paths.append(folder / f"{name}.png")
        fig.savefig(paths[-1], dpi=90)
        plt.close(fig)
    tracks = _tracks(spec, source)
    if tracks:
        paths.append(folder / "tracks.png")
        _tracks_plot(plt, spec, tracks, paths[-1])
    return paths


def _tracks(spec, source) -> list:
    """The kept trajectories (rows with a non-empty track), sorted by sample."""
    if not spec.trajectories:
        return []
    if isinstance(source, (str, os.PathLike)):
        import pyarrow.parquet as pq

        rows = []
        for part in parts(source):
            rows += pq.read_table(part, columns=["sample", *TRACKS],
                                  filters=[("sample", "<", spec.trajectories)]).to_pylist()
    else:
        rows = [r for r in source if r["sample"] < spec.trajectories]
    return sorted((r for r in rows if r.get("track_t")), key=lambda r: r["sample"])


def track_marks(sc: dict, track: dict) -> dict:
    """Where tracks.png marks a kept track, as (east, north) [m]: "execute" (the position at
    ``approach_time``) and, for a turning circle, "advance" (the along-track foot of the 90 deg
    point on the approach line), "90" and "180" (the positions at 90 and 180 deg of heading
    change), with "along"/"across" [m] at 90 and 180 deg (advance, transfer, tactical
    diameter = along90, |across90|, |across180|)."""
    from marine_sim.campaign import manoeuvres

    t, n, e, psi = (np.asarray(track[c], dtype=float) for c in
                    ("track_t", "track_north", "track_east", "track_yaw"))
    i0, along, across, dpsi = manoeuvres.track_frame(t, n, e, psi, sc["approach_time"])
    out = {"execute": (e[i0], n[i0])}
    if sc["type"] != "turning_circle":
        return out
    c, s_ = math.cos(psi[i0]), math.sin(psi[i0])
    for level, name in ((0.5 * math.pi, "90"), (math.pi, "180")):
        when, _ = manoeuvres.crossing(t, np.abs(dpsi), level, i0)
        if math.isfinite(when):
            a, x = float(np.interp(when, t, along)), float(np.interp(when, t, across))
            out[name] = (e[i0] + a * s_ + x * c, n[i0] + a * c - x * s_)
            out[f"along{name}"], out[f"across{name}"] = a, x
            if name == "90":
                out["advance"] = (e[i0] + a * s_, n[i0] + a * c)
    return out


def _tracks_plot(plt, spec, tracks, path) -> None:
    sc = spec.scenario
    fig, ax = plt.subplots(figsize=(6, 6))
    for k, r in enumerate(tracks):
        ax.plot(r["track_east"], r["track_north"], lw=0.8)
        m, first = track_marks(sc, r), k == 0
        ax.plot(*m["execute"], "ko", ms=4, label="execute point" if first else None)
        if "90" in m:
            ax.plot(*m["90"], "r^", ms=5, label="90 deg: advance, transfer" if first else None)
            if first:      # advance along the approach line, transfer across it
                ax.plot([m["execute"][0], m["advance"][0], m["90"][0]],
                        [m["execute"][1], m["advance"][1], m["90"][1]], "k--", lw=0.7,
                        label=f"advance {m['along90']:.3g} m, transfer "
                              f"{abs(m['across90']):.3g} m")
        if "180" in m:
            ax.plot(*m["180"], "bs", ms=5, label="180 deg: tactical diameter" if first else None)
            if first:
                ax.annotate(f"tactical diameter {abs(m['across180']):.3g} m", m["180"],
                            fontsize=8, xytext=(5, 5), textcoords="offset points")
    ax.set(xlabel="east [m]", ylabel="north [m]", aspect="equal",
           title=f"{len(tracks)} tracks of {sc['type']}")
    ax.legend(fontsize=7, loc="best")
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _hist_panel(ax, m, spec, source, stats):
    y = column(spec, source, m)
    ax.hist(y[np.isfinite(y)], bins=30)
    ax.set(xlabel=label(m), ylabel="samples", title=f"{stats['mean']:.4g} ± {stats['std']:.2g}")


def _scatter_panel(ax, m, spec, source, stats):
    if not stats["src"]:
        return
    p = max(stats["src"], key=lambda k: abs(stats["src"][k]) if math.isfinite(
        stats["src"][k]) else -1)
    x, y = column(spec, source, p), column(spec, source, m)
    step = max(1, math.ceil(x.size / SCATTER_POINTS))
    ax.plot(x[::step], y[::step], ".", ms=3)
    ax.set(xlabel=label(p), ylabel=label(m), title=f"SRC {stats['src'][p]:.2f}")
