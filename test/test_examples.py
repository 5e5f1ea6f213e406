"""The example scripts (docs/usage.md) run as documented and give what they claim."""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path
from support.timing import slack

ROOT = Path(__file__).resolve().parents[1]


def test_identify_surge_example_recovers_the_vehicle_file_within_3_sigma(tmp_path):
    proc = subprocess.run([sys.executable, str(ROOT / "examples" / "identify_surge.py"),
                           "--out", str(tmp_path)], capture_output=True, text=True,
                          timeout=slack(300.0))
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "uris_surge.csv").stat().st_size > 10_000
    rows = [line for line in proc.stdout.splitlines()
            if line.split() and line.split()[0] in ("mass_eff", "linear_damping",
                                                     "quadratic_damping", "bias")]
    assert len(rows) == 4, proc.stdout
    z = [float(v) for v in re.findall(r"z\s+([+-]\d+\.\d)", "\n".join(rows))]
    assert len(z) == 8 and max(abs(v) for v in z) < 3.0, proc.stdout


def test_romeo_heave_example_prints_the_seeds_table():
    """examples/romeo_heave.py: the eta model's row within the lecture's sigma of the file, the
    standard model's k_w inflated (the recovery itself is tested in test/identification/test_identification_romeo.py)."""
    proc = subprocess.run([sys.executable, str(ROOT / "examples" / "romeo_heave.py")],
                          capture_output=True, text=True, timeout=slack(300.0))
    assert proc.returncode == 0, proc.stderr
    rows = {line.split()[0]: line for line in proc.stdout.splitlines() if line.split()}
    num = r"([+-]?\d+\.\d+)"
    lin = re.match(rf"linear_damping\s+{num}\s+{num} ± {num}\s+{num} ± {num}",
                   rows["linear_damping"])
    eta = re.match(rf"eta\s+{num}\s+-\s+{num} ± {num}", rows["eta"])
    assert lin and eta, proc.stdout
    truth, std_kw, _, eta_kw, _ = map(float, lin.groups())
    assert abs(eta_kw - truth) < 12.0 and std_kw > truth
    assert abs(float(eta.group(2)) - 0.57) < 0.03
    assert len([r for r in rows if r.startswith("romeo-heave-")]) == 5
