"""``marine-sim world`` as a user runs it (a real subprocess)."""
from __future__ import annotations

import csv

from support.cli import run


def test_world_runs_every_vehicle_on_one_clock(tmp_path):
    out = tmp_path / "poses.csv"
    p = run("world", "fleet", "--duration", "1.0", "--real-time-factor", "0", "--quiet",
            "--csv", str(out), "--command", "rov1=10,10,-10,-10,0,0,0,0")
    assert "3 vehicles [rov1, rov2, auv]" in p.stdout
    rows = list(csv.DictReader(out.open()))
    by = {}
    for r in rows:
        by.setdefault(r["vehicle"], []).append(r)
    assert set(by) == {"rov1", "rov2", "auv"}
    stamps = {n: [r["t"] for r in v] for n, v in by.items()}
    assert stamps["rov1"] == stamps["rov2"] == stamps["auv"] and len(stamps["rov1"]) == 50
    # the held command moves rov1 off its start; rov2 and the URIS stay where they began
    first, last = by["rov1"][0], by["rov1"][-1]
    assert abs(float(last["north"]) - float(first["north"])) > 0.01
    assert abs(float(by["rov2"][-1]["north"]) - 5.0) < 1e-3
    assert abs(float(by["auv"][-1]["east"]) - 5.0) < 1e-3


def test_a_bad_world_is_refused_in_one_line_naming_the_entry(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("vehicles:\n"
                   "  - {name: a, vehicle: uris, start: [0, 0, 1, 0]}\n"
                   "  - {name: a, vehicle: uris, start: [3, 0, 1, 0]}\n")
    p = run("world", str(bad), "--duration", "0.1", check=False)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "vehicles[1] (a).name" in lines[0] and "duplicate" in lines[0]


def test_a_command_for_an_unknown_vehicle_is_refused():
    p = run("world", "fleet", "--duration", "0.1", "--command", "rov9=1,2", check=False)
    assert p.returncode == 2 and "rov9" in p.stderr
