"""The README's example scripts run as documented and give what they claim."""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_identify_surge_example_recovers_the_vehicle_file_within_3_sigma(tmp_path):
    proc = subprocess.run([sys.executable, str(ROOT / "examples" / "identify_surge.py"),
                           "--out", str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "uris_surge.csv").stat().st_size > 10_000
    rows = [line for line in proc.stdout.splitlines()
            if line.split() and line.split()[0] in ("mass_eff", "linear_damping",
                                                     "quadratic_damping", "bias")]
    assert len(rows) == 4, proc.stdout
    z = [float(v) for v in re.findall(r"z\s+([+-]\d+\.\d)", "\n".join(rows))]
    assert len(z) == 8 and max(abs(v) for v in z) < 3.0, proc.stdout
