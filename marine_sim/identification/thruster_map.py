"""The thruster's static map from a bollard / pool test (Indiveri 2004 pp. 71-72): thrust against
the command, one coefficient per direction, by least squares."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from marine_sim.identification.errors import IdentificationError
from marine_sim.identification.least_squares import solve


@dataclass(frozen=True)
class ThrusterMap:
    """Static thruster map T = C_f V|V| (V >= 0), T = C_r V|V| (V < 0) (Indiveri 2004 p. 71-72:
    tau = C_t n|n|, and with the motor dynamics neglected tau = C_t V|V|).

    c_forward, c_reverse: positive magnitudes [N / unit^2] (unit of the command: V, rpm, ...);
    *_std their standard deviations; residual_std [N]; n samples; chi2/dof_count as in
    :class:`Identification` when a thrust-noise std was given.
    """

    c_forward: float
    c_forward_std: float
    c_reverse: float
    c_reverse_std: float
    residual_std: float
    n: int
    chi2: float | None
    dof_count: int

    def thrust(self, command) -> np.ndarray:
        v = np.asarray(command, dtype=float)
        return np.where(v >= 0, self.c_forward, self.c_reverse) * v * np.abs(v)

    def to_dict(self) -> dict:
        return {"c_forward": self.c_forward, "c_forward_std": self.c_forward_std,
                "c_reverse": self.c_reverse, "c_reverse_std": self.c_reverse_std,
                "residual_std": self.residual_std, "n": self.n, "chi2": self.chi2,
                "dof_count": self.dof_count}


def fit_thruster_map(command, thrust, *, noise_std: float | None = None,
                     where: str = "thruster log") -> ThrusterMap:
    """Least squares of thrust [N] on [V+^2, -V-^2] (V+ = max(V, 0), V- = min(V, 0)) from a
    static (bollard / pool) test: one (command, steady thrust) pair per row."""
    v = np.asarray(command, dtype=float).reshape(-1)
    f = np.asarray(thrust, dtype=float).reshape(-1)
    if v.size != f.size:
        raise IdentificationError(f"{where}: {v.size} commands but {f.size} thrust values")
    bad = np.flatnonzero(~(np.isfinite(v) & np.isfinite(f)))
    if bad.size:
        raise IdentificationError(f"{where}: NaN/Inf in rows {bad[:5].tolist()}; remove them")
    if not (np.count_nonzero(v > 0) >= 2 and np.count_nonzero(v < 0) >= 2):
        raise IdentificationError(
            f"{where}: the forward and the reverse coefficient each need at least 2 samples "
            f"with V > 0 and with V < 0 (got {np.count_nonzero(v > 0)} and "
            f"{np.count_nonzero(v < 0)}): run the static test in both directions")
    H = np.column_stack([np.maximum(v, 0.0) ** 2, -np.minimum(v, 0.0) ** 2])
    fit = solve(H, f, ("c_forward", "c_reverse"), where=where,
                hints={"c_forward": "Use several forward commands.",
                       "c_reverse": "Use several reverse commands."})
    chi2 = fit.J / noise_std ** 2 if noise_std else None
    return ThrusterMap(c_forward=fit.value("c_forward"), c_forward_std=float(fit.std[0]),
                       c_reverse=fit.value("c_reverse"), c_reverse_std=float(fit.std[1]),
                       residual_std=math.sqrt(fit.residual_var), n=fit.n, chi2=chi2,
                       dof_count=fit.dof)
