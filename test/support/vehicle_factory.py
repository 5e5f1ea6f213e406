"""Builds real vehicle YAML files for tests (written to disk and loaded by the real loader)."""
from __future__ import annotations

import copy
from pathlib import Path

import yaml

from marine_sim.vehicle.file import load_vehicle

BASE = {
    "name": "testhull",
    "type": "submerged",
    "rigid_body": {"mass": 30.0, "inertia": [0.3468, 0.3468, 0.3468],
                   "center_of_gravity": [0.0, 0.0, 0.0]},
    "hydrostatics": {"weight": 294.0, "buoyancy": 294.0, "center_of_buoyancy": [0, 0, 0]},
    "added_mass": [5.0, 5.0, 5.0, 0.4, 0.4, 1.4],
    "damping": {"linear": [16.0, 16.0, 16.0, 0.5, 0.5, 2.5], "quadratic": [0] * 6},
}


def write_vehicle(tmp_path: Path, changes: dict | None = None, name: str = "testhull.yaml",
                  base: dict | None = None) -> Path:
    """Deep-merge ``changes`` into a copy of ``base`` (default BASE), write it as YAML.
    A value of None deletes the key."""
    doc = copy.deepcopy(base if base is not None else BASE)
    _merge(doc, changes or {})
    path = Path(tmp_path) / name
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def make_vehicle(tmp_path: Path, changes: dict | None = None, **kw):
    return load_vehicle(write_vehicle(tmp_path, changes, **kw))


def _merge(doc: dict, changes: dict) -> None:
    for key, value in changes.items():
        if value is None:
            doc.pop(key, None)
        elif isinstance(value, dict) and isinstance(doc.get(key), dict):
            _merge(doc[key], value)
        else:
            doc[key] = value
