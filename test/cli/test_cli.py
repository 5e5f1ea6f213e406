"""The `marine-sim` console script, run as a user runs it (a real subprocess)."""
from __future__ import annotations

import csv
import io
import os
import subprocess

import numpy as np
import pytest

from support.cli import CLI, run

from marine_sim.vehicle.file import load_vehicle


def read_csv(text):
    rows = list(csv.reader(io.StringIO(text)))
    return rows[0], np.array(rows[1:], dtype=float)


def test_help_documents_options_with_units():
    out = run("simulate", "--help").stdout
    for option in ("--duration", "--dt", "--wrench", "--current", "--initial", "--out",
                   "--plot", "--thrusters", "--mode", "--fins"):
        assert option in out
    assert "[s]" in out and "[m/s]" in out and "N m" in out


def test_simulate_to_stdout_header_and_rows():
    proc = run("simulate", "uris", "--duration", "2", "--dt", "0.5", "--wrench", "10,0,0,0,0,0")
    header, data = read_csv(proc.stdout)
    assert header[:13] == ["t", "x", "y", "z", "roll", "pitch", "yaw",
                           "u", "v", "w", "p", "q", "r"]
    np.testing.assert_allclose(data[:, 0], [0, 0.5, 1.0, 1.5, 2.0])
    hull = load_vehicle("uris").hull            # (m + X_udot) u_dot + X_u u = X
    m, xu = hull.mass + hull.added_mass[0, 0], hull.linear_damping[0, 0]
    u_expected = 10 / xu * (1 - np.exp(-2.0 * xu / m))
    assert data[-1, 7] == pytest.approx(u_expected, rel=1e-6)


@pytest.mark.parametrize("vehicle", ["uris", "remus100", "bluerov2_heavy", "otter"])
def test_simulate_starts_where_the_vehicle_rests(vehicle):
    """No --initial: no input, no motion (the start depth is printed on stderr)."""
    proc = run("simulate", vehicle, "--duration", "5", "--dt", "1")
    _header, data = read_csv(proc.stdout)
    assert "start at rest" in proc.stderr and "depth" in proc.stderr
    np.testing.assert_allclose(data[:, 1:13], data[:1, 1:13].repeat(len(data), 0), atol=1e-6)
    assert (data[0, 3] == 0.0) == (vehicle == "otter")        # only the surface craft at 0


def test_simulate_to_file_with_plot_and_current(tmp_path):
    out, png = tmp_path / "run.csv", tmp_path / "run.png"
    run("simulate", "bluerov2_heavy", "--duration", "3", "--current", "0.2,0,0",
        "--initial", "0,0,5,0,0,0.5,0,0,0,0,0,0", "--out", str(out), "--plot", str(png))
    header, data = read_csv(out.read_text())
    assert data.shape[0] == 31
    assert data[0, 3] == 5.0 and data[0, 6] == 0.5
    assert data[-1, 1] > 0.05  # carried north by the current
    assert png.stat().st_size > 10_000 and png.read_bytes()[:4] == b"\x89PNG"


def test_simulate_unknown_vehicle_is_a_clear_error():
    proc = run("simulate", "urs", check=False)
    assert proc.returncode == 2
    assert "unknown vehicle" in proc.stderr and "did you mean `uris`" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_simulate_wrong_wrench_length():
    proc = run("simulate", "uris", "--wrench", "1,2,3", check=False)
    assert proc.returncode == 2 and "expected 6" in proc.stderr


def test_vehicles_lists_shipped_files():
    out = run("vehicles").stdout
    for name in ("uris", "bluerov2_heavy", "remus100", "otter"):
        assert name in out


def test_pure_python_fallback_gives_the_same_trajectory():
    """MARINE_SIM_NO_JIT=1 runs the same kernels uncompiled; results agree to rounding."""
    args = ["simulate", "remus100", "--duration", "1", "--dt", "0.5",
            "--initial", "0,0,0,0.1,0.05,0,1.5,0.1,0,0,0,0.05", "--wrench", "10,0,0,0,0,0.2"]
    jit = read_csv(run(*args).stdout)[1]
    env = dict(os.environ, MARINE_SIM_NO_JIT="1")
    proc = subprocess.run(CLI + args, capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr
    nojit = read_csv(proc.stdout)[1]
    np.testing.assert_allclose(nojit, jit, rtol=1e-10, atol=1e-12)
