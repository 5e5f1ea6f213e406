"""Ordinary least squares with the lecture notes' statistics (Indiveri 2004 pp. 67-70; Unit 02
URIS pages).

For y = H theta + eps with E[eps] = 0 and cov(eps) = sigma^2 I (p. 67):

* theta_LS = (H^T H)^-1 H^T y (solved by a column-scaled SVD, never by forming the inverse);
* J_LS = ||y - H theta_LS||^2, residual variance sigma_hat^2 = J_LS / (n - m);
* cov(theta_LS) = sigma^2 (H^T H)^-1 (p. 68, property 3), stds = sqrt(diag);
* under-fitting (p. 69): J_LS / sigma^2 is chi^2 with n - m degrees of freedom, a moderately
  good fit has chi^2 ~ n - m;
* over-fitting / significance (p. 70): h0 "theta_i = 0" is accepted at level a when
  100 sigma_i / |theta_i| > f(a) = 100 / z_(1 - a/2)  (a = 5 %: f = 51.02 %), i.e. the
  term can be dropped;
* pooling (Unit 02 tables, "Mean" rows): the arithmetic mean of the experiments' theta and of
  their sigma; the inverse-variance weighted mean is given alongside.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from statistics import NormalDist

import numpy as np

from marine_sim.identification.errors import IdentificationError

#: condition number (of the column-normalised regressor) above which H is called singular
MAX_CONDITION = 1e8


@dataclass(frozen=True)
class LSFit:
    """A least-squares solution and its statistics (rows assumed independent, equal variance)."""

    names: tuple
    theta: np.ndarray
    cov: np.ndarray
    residuals: np.ndarray
    J: float
    n: int
    condition: float

    @property
    def m(self) -> int:
        return int(self.theta.size)

    @property
    def dof(self) -> int:
        """n - m: degrees of freedom of the residual (and of the chi^2 test)."""
        return self.n - self.m

    @property
    def residual_var(self) -> float:
        return self.J / self.dof

    @property
    def std(self) -> np.ndarray:
        return np.sqrt(np.maximum(np.diag(self.cov), 0.0))

    def value(self, name: str) -> float:
        return float(self.theta[self.names.index(name)])


def solve(H, y, names, *, where: str = "log", hints: dict | None = None) -> LSFit:
    """theta_LS = (H^T H)^-1 H^T y with cov = sigma_hat^2 (H^T H)^-1, sigma_hat^2 = J/(n - m).

    Raises :class:`IdentificationError` when n <= m, when a column is identically zero or when
    the column-normalised H has a condition number above MAX_CONDITION; the message names
    the parameters that cannot be separated and, from ``hints`` (name -> text), what
    experiment would separate them.
    """
    H = np.asarray(H, dtype=float)
    y = np.asarray(y, dtype=float)
    names = tuple(names)
    hints = hints or {}
    n, m = H.shape
    if n <= m + 1:
        raise IdentificationError(f"{where}: {n} regression rows for {m} parameters; at least "
                                  f"{m + 2} are needed: log longer or at a higher rate")
    norms = np.sqrt(np.sum(H * H, axis=0))
    zero = [names[i] for i in range(m) if not norms[i] > 0]
    if zero:
        raise IdentificationError(f"{where}: singular regressor: the column of "
                                  f"{', '.join(zero)} is identically zero; "
                                  + " ".join(hints.get(z, "") for z in zero).strip())
    Hs = H / norms
    u, s, vt = np.linalg.svd(Hs, full_matrices=False)
    cond = float(s[0] / s[-1]) if s[-1] > 0 else math.inf
    if not cond < MAX_CONDITION:
        v = np.abs(vt[-1])
        involved = [names[i] for i in np.argsort(-v) if v[i] > 0.2]
        advice = " ".join(dict.fromkeys(hints.get(p, "") for p in involved)).strip()
        raise IdentificationError(
            f"{where}: singular regressor (condition number {cond:.3g}): the data cannot "
            f"separate {' and '.join(involved)}. {advice}".rstrip())
    theta_s = vt.T @ ((u.T @ y) / s)
    theta = theta_s / norms
    r = y - H @ theta
    J = float(r @ r)
    inv_s = (vt.T / s) @ (vt / s[:, None])          # (Hs^T Hs)^-1
    cov_unit = inv_s / np.outer(norms, norms)       # (H^T H)^-1
    cov = (J / (n - m)) * cov_unit
    return LSFit(names=names, theta=theta, cov=cov, residuals=r, J=J, n=n, condition=cond)


def significance_threshold(level: float = 0.05) -> float:
    """f(a)/100 = 1 / z_(1 - a/2): 0.5102 for a = 5 % (Indiveri 2004 p. 70)."""
    if not 0.0 < level < 1.0:
        raise IdentificationError(f"significance level must be in (0, 1), got {level}")
    return 1.0 / NormalDist().inv_cdf(1.0 - level / 2.0)


def is_significant(value: float, std: float, level: float = 0.05) -> bool:
    """True when h0 "parameter = 0" is rejected: sigma/|theta| < f(a) (Indiveri 2004 p. 70)."""
    if value == 0.0:
        return False
    return bool(std / abs(value) < significance_threshold(level))


def chi2_sf(x: float, k: float) -> float:
    """P(chi^2_k > x) (scipy when available, else the Wilson-Hilferty approximation)."""
    try:
        from scipy.stats import chi2

        return float(chi2.sf(x, k))
    except ImportError:  # pragma: no cover - scipy is a declared test dependency
        z = ((x / k) ** (1 / 3) - (1 - 2 / (9 * k))) / math.sqrt(2 / (9 * k))
        return 1.0 - NormalDist().cdf(z)


def f_sf(x: float, d1: float, d2: float) -> float:
    """P(F_(d1, d2) > x)."""
    try:
        from scipy.stats import f

        return float(f.sf(x, d1, d2))
    except ImportError:  # pragma: no cover
        # F ~ (chi2_d1/d1)/(chi2_d2/d2); normal approximation of log F for large dofs
        var = 2 / d1 + 2 / d2
        return 1.0 - NormalDist(0.0, math.sqrt(var)).cdf(math.log(max(x, 1e-300)))


def pooled_mean(values: np.ndarray, stds: np.ndarray) -> dict:
    """Pool per-experiment estimates (rows = experiments, columns = parameters).

    ``mean``/``mean_std``: arithmetic means of the values and of the stds, as the lecture notes'
    "Mean" rows; ``weighted``/``weighted_std``: inverse-variance weighted mean and its std;
    ``spread``: the sample std of the values across experiments (large compared with the
    stds means the experiments disagree, i.e. a model or experiment problem).
    """
    v = np.asarray(values, dtype=float)
    s = np.asarray(stds, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        w = np.where(s > 0, 1.0 / s ** 2, 0.0)
        wsum = w.sum(axis=0)
        weighted = np.where(wsum > 0, (w * v).sum(axis=0) / np.where(wsum > 0, wsum, 1), v.mean(0))
        wstd = np.where(wsum > 0, 1.0 / np.sqrt(np.where(wsum > 0, wsum, 1)), 0.0)
    spread = v.std(axis=0, ddof=1) if v.shape[0] > 1 else np.zeros(v.shape[1])
    return {"mean": v.mean(axis=0), "mean_std": s.mean(axis=0), "weighted": weighted,
            "weighted_std": wstd, "spread": spread}
