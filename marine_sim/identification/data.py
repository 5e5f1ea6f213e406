"""Logged single-DOF experiments: validation and CSV (MCAP of the simulator node and the
format dispatch :func:`~marine_sim.identification.logs.load_log`: :mod:`.logs`).

An :class:`Experiment` holds, for ONE degree of freedom i (NED world / FRD body, SI):

* ``t`` [s], strictly increasing and uniformly sampled (validated; a jittery clock is
  resampled by linear interpolation onto its median step, see :func:`validate`);
* ``tau`` [N or N m], the generalised force tau_i applied in that DOF;
* ``vel`` [m/s or rad/s] the body velocity nu_i and/or ``pos`` [m or rad] the matching
  position (displacement along the body axis for translations, the Euler angle for rotations).

The experiment is the lecture notes' uncoupled single-DOF test (Unit 02 "Model Identification - URIS
UUV"; Indiveri 2004 p. 66, 73): only DOF i is excited, the others stay near zero.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from marine_sim.identification.errors import IdentificationError

DOFS = ("surge", "sway", "heave", "roll", "pitch", "yaw")
#: units of (tau, vel, pos) per DOF
UNITS = {d: ("N", "m/s", "m") if i < 3 else ("N m", "rad/s", "rad") for i, d in enumerate(DOFS)}

#: fewest samples a log must have after validation
MIN_SAMPLES = 30


def dof_index(dof: str) -> int:
    """Index 0..5 of a DOF name (surge, sway, heave, roll, pitch, yaw)."""
    try:
        return DOFS.index(dof)
    except ValueError:
        raise IdentificationError(f"unknown DOF {dof!r}; use one of {', '.join(DOFS)}") from None


@dataclass(frozen=True)
class Experiment:
    """One logged run of one DOF (arrays are 1-D float64 of equal length)."""

    t: np.ndarray
    tau: np.ndarray
    vel: np.ndarray | None = None
    pos: np.ndarray | None = None
    dof: str = "surge"
    name: str = "experiment"
    notes: tuple = field(default_factory=tuple)

    @property
    def n(self) -> int:
        return int(self.t.size)

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0])

    @property
    def units(self) -> tuple[str, str, str]:
        return UNITS[self.dof]


def _column(values, name: str, n: int, where: str) -> np.ndarray:
    arr = np.asarray(values, dtype=float).reshape(-1)
    if arr.size != n:
        raise IdentificationError(f"{where}: column `{name}` has {arr.size} values but `t` has "
                                  f"{n}; every column needs one value per sample")
    return arr


def make_experiment(t, tau, vel=None, pos=None, *, dof: str = "surge",
                    name: str = "experiment", resample_jitter: float = 1e-3) -> Experiment:
    """Build and :func:`validate` an experiment from arrays (see :class:`Experiment`)."""
    dof_index(dof)
    t = np.asarray(t, dtype=float).reshape(-1)
    exp = Experiment(t=t, tau=_column(tau, "tau", t.size, name),
                     vel=None if vel is None else _column(vel, "vel", t.size, name),
                     pos=None if pos is None else _column(pos, "pos", t.size, name),
                     dof=dof, name=name)
    return validate(exp, resample_jitter=resample_jitter)


def _rows(idx: np.ndarray, t: np.ndarray, limit: int = 5) -> str:
    shown = ", ".join(f"{int(i)} (t = {t[i]:.6g} s)" if math.isfinite(t[i]) else f"{int(i)}"
                      for i in idx[:limit])
    more = f" and {idx.size - limit} more" if idx.size > limit else ""
    return shown + more


def _check_timestamps(where: str, t: np.ndarray, min_samples: int) -> tuple:
    """Raise for too few samples, duplicate, unsorted or gapped timestamps t [s]. Returns
    (the steps np.diff(t), their median h)."""
    if t.size < min_samples:
        raise IdentificationError(
            f"{where}: only {t.size} samples; at least {min_samples} are needed (and many "
            "more for useful standard deviations): log longer or at a higher rate")
    d = np.diff(t)
    dup = np.flatnonzero(d == 0)
    if dup.size:
        raise IdentificationError(
            f"{where}: duplicate timestamps at rows {_rows(dup + 1, t)}; each sample needs its "
            "own time (remove repeated rows, or log with a finer clock)")
    back = np.flatnonzero(d < 0)
    if back.size:
        i = int(back[0]) + 1
        raise IdentificationError(
            f"{where}: timestamps are not sorted: row {i} (t = {t[i]:.6g} s) comes before the "
            f"previous row's t = {t[i - 1]:.6g} s ({back.size} such place(s)); sort the log by "
            "time (or split it if it concatenates several runs)")
    h = float(np.median(d))
    gaps = np.flatnonzero(d > 5.0 * h)
    if gaps.size:
        i = int(gaps[0])
        raise IdentificationError(
            f"{where}: gap of {d[i]:.6g} s after row {i} (t = {t[i]:.6g} s), more than 5x the "
            f"median step {h:.6g} s ({gaps.size} gap(s)); split the log at the gaps into "
            "separate experiments (they can be pooled) or re-log without dropouts")
    return d, h


def _check_excited(exp: Experiment, where: str) -> None:
    """Raise when tau is constant or the logged signal never changes (nothing to identify)."""
    tau = exp.tau
    span = float(np.max(tau) - np.min(tau))
    scale = max(float(np.max(np.abs(tau))), 1e-300)
    if span <= 1e-9 * scale or span == 0.0:
        raise IdentificationError(
            f"{where}: the {exp.dof} DOF was never excited: tau is constant "
            f"(= {tau[0]:.6g} {UNITS[exp.dof][0]}) over the whole log, so gamma (1/m_eff) "
            "cannot be separated from the bias; run an experiment with steps or a sine in "
            f"the {exp.dof} force/moment")
    sig = exp.vel if exp.vel is not None else exp.pos
    if float(np.ptp(sig)) == 0.0:
        col = "vel" if exp.vel is not None else "pos"
        raise IdentificationError(
            f"{where}: `{col}` never changes, the vehicle did not move in {exp.dof}; check that "
            "the right DOF/column was logged, or use a larger force so the vehicle moves")


def validate(exp: Experiment, *, resample_jitter: float = 1e-3,
             min_samples: int = MIN_SAMPLES) -> Experiment:
    """Check a log and return it on a uniform time grid.

    Raises :class:`IdentificationError` for: no velocity and no position column; NaN/Inf
    values (naming the rows); unsorted or duplicate timestamps (naming the first offender);
    gaps (a step > 5x the median); fewer than ``min_samples`` samples; a DOF that was never
    excited (tau constant) or never moved. Timestamps whose spread around the median step
    exceeds ``resample_jitter`` (relative) are resampled by linear interpolation onto the
    median step (recorded in ``notes``), because the Savitzky-Golay filters and the
    integral regressors assume a uniform step.
    """
    where = exp.name
    if exp.vel is None and exp.pos is None:
        raise IdentificationError(f"{where}: the log has neither a `vel` nor a `pos` column; "
                                  "log the DOF's velocity [m/s, rad/s] or position [m, rad]")
    cols = {"t": exp.t, "tau": exp.tau}
    if exp.vel is not None:
        cols["vel"] = exp.vel
    if exp.pos is not None:
        cols["pos"] = exp.pos
    for name, col in cols.items():
        bad = np.flatnonzero(~np.isfinite(col))
        if bad.size:
            raise IdentificationError(
                f"{where}: {bad.size} row(s) have NaN/Inf in column `{name}`: rows "
                f"{_rows(bad, exp.t)} (0-based data rows); remove those rows or re-log "
                "(a dropped sensor message must not be written as NaN)")
    t = exp.t
    d, h = _check_timestamps(where, t, min_samples)
    notes = list(exp.notes)
    if np.max(np.abs(d - h)) > resample_jitter * h:
        n = int(math.floor((t[-1] - t[0]) / h + 1e-9)) + 1
        tu = t[0] + h * np.arange(n)
        exp = replace(exp, t=tu, tau=np.interp(tu, t, exp.tau),
                      vel=None if exp.vel is None else np.interp(tu, t, exp.vel),
                      pos=None if exp.pos is None else np.interp(tu, t, exp.pos))
        notes.append(f"timestamps jitter by up to {np.max(np.abs(d - h)) / h:.1%} of the "
                     f"{h:.6g} s step: resampled onto a uniform grid by linear interpolation")
    _check_excited(exp, where)
    return replace(exp, notes=tuple(notes))


# --------------------------------------------------------------------------- CSV
def load_csv(path, dof: str, *, resample_jitter: float = 1e-3) -> Experiment:
    """Read a CSV log: header with `t` [s], `tau` [N | N m] and `vel` and/or `pos`.

    Extra columns are ignored; `#` lines are comments. Raises :class:`IdentificationError`
    for a missing column, a non-numeric cell (naming the line) or any :func:`validate` issue.
    """
    path = Path(path)
    where = str(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise IdentificationError(f"{where}: cannot read the log ({exc.strerror})") from None
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise IdentificationError(f"{where}: empty log")
    reader = csv.reader(lines)
    header = [h.strip() for h in next(reader)]
    for need in ("t", "tau"):
        if need not in header:
            raise IdentificationError(f"{where}: no `{need}` column in the header {header}; "
                                      "the header must name `t`, `tau` and `vel` and/or `pos`")
    if "vel" not in header and "pos" not in header:
        raise IdentificationError(f"{where}: the header {header} has neither `vel` nor `pos`")
    idx = {h: header.index(h) for h in ("t", "tau", "vel", "pos") if h in header}
    data = {h: [] for h in idx}
    for lineno, row in enumerate(reader, start=2):
        if len(row) < len(header):
            raise IdentificationError(f"{where}: data line {lineno} has {len(row)} cells, the "
                                      f"header has {len(header)}")
        for h, i in idx.items():
            cell = row[i].strip()
            try:
                data[h].append(float(cell) if cell else math.nan)
            except ValueError:
                raise IdentificationError(f"{where}: data line {lineno}, column `{h}`: "
                                          f"{cell!r} is not a number") from None
    return make_experiment(data["t"], data["tau"], data.get("vel"), data.get("pos"), dof=dof,
                           name=where, resample_jitter=resample_jitter)


def write_csv(path, exp: Experiment) -> None:
    """Write an experiment as a CSV log readable by :func:`load_csv`."""
    cols = [("t", exp.t), ("tau", exp.tau)]
    if exp.vel is not None:
        cols.append(("vel", exp.vel))
    if exp.pos is not None:
        cols.append(("pos", exp.pos))
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([c[0] for c in cols])
        for row in zip(*[c[1] for c in cols]):
            w.writerow([repr(float(v)) for v in row])
