"""Reference data for the spectrum check of the wave model: mhkit's (the U.S. DOE's Marine and
Hydrokinetic Toolkit, PyPI ``mhkit``) Pierson-Moskowitz and JONSWAP spectra for stated
parameters, so that the test compares against the field's library on every run, not only
where mhkit installs.

    python tools/mhkit_spectra.py [OUT.json]    (default test/data/waves/mhkit_spectra.json)

Writes, per case (Hs [m], Tp [s], gamma), the frequencies f [Hz] and mhkit's S(f) [m^2/Hz] of
``mhkit.wave.resource.pierson_moskowitz_spectrum(f, Tp, Hs)`` and
``jonswap_spectrum(f, Tp, Hs, gamma)``, with mhkit's version. Needs ``pip install mhkit``
(its wave module also imports statsmodels and scikit-learn, which the test extras do not
carry); test/core/test_core_waves.py also compares live when mhkit is importable.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

CASES = ((1.5, 6.0, 3.3), (1.0, 5.0, 1.0), (4.0, 10.0, 2.0), (0.5, 3.0, 5.0))
FREQUENCIES = np.linspace(0.04, 1.2, 117)      # Hz


def compute(cases=CASES, f=FREQUENCIES) -> dict:
    import mhkit
    from mhkit.wave import resource

    out = {"mhkit": mhkit.__version__, "frequencies_hz": [float(x) for x in f], "cases": []}
    for hs, tp, gamma in cases:
        pm = np.asarray(resource.pierson_moskowitz_spectrum(f, tp, hs)).ravel()
        js = np.asarray(resource.jonswap_spectrum(f, tp, hs, gamma=gamma)).ravel()
        out["cases"].append({"hs": hs, "tp": tp, "gamma": gamma,
                             "pierson_moskowitz": [float(x) for x in pm],
                             "jonswap": [float(x) for x in js]})
    return out


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    root = Path(__file__).resolve().parents[1]
    out = Path(argv[0]) if argv else root / "test" / "data" / "waves" / "mhkit_spectra.json"
    out.write_text(json.dumps(compute(), indent=1) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
