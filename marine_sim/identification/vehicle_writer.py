"""Write identified added mass and damping into a copy of a vehicle file.

The copy is made by targeted text edits of the `added_mass:` and `damping: linear:/quadratic:`
flow lists (``[a, b, c, d, e, f]`` on one line), so every comment and all other formatting of
the file are kept; a header comment records what was changed and from which log. The result is
re-loaded with :func:`marine_sim.vehicle.file.load_vehicle` and checked. Files whose entries are
not one-line 6-vectors (a 6x6 matrix, a block list) fall back to a full YAML rewrite, which
loses the comments (the returned notes say so).
"""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import yaml

from marine_sim.identification.data import dof_index
from marine_sim.identification.errors import IdentificationError

_FLOW = re.compile(r"^(?P<head>\s*(?P<key>[A-Za-z_]+):\s*)\[(?P<body>[^\]\[]*)\](?P<tail>.*)$")


def rigid_term(hull, dof: str) -> float:
    """Diagonal entry of M_RB for the DOF (m for translations, I_o for rotations) [kg, kg m^2]."""
    i = dof_index(dof)
    return float(np.asarray(hull.rigid_body_mass)[i, i])


def _clip(value: float, std: float, what: str, notes: list) -> float:
    if value >= 0:
        return value
    if value > -3.0 * std:
        notes.append(f"{what} estimate {value:.4g} ± {std:.2g} is negative but within 3 sigma "
                     "of 0: written as 0")
        return 0.0
    raise IdentificationError(f"the estimated {what} is {value:.4g} ± {std:.2g}, significantly "
                              "negative: not written. Check the vehicle file's rigid-body "
                              "mass/inertia and the sign convention of the log")


def _set_flow_item(line: str, i: int, value: float) -> str | None:
    m = _FLOW.match(line)
    if not m:
        return None
    items = [x.strip() for x in m.group("body").split(",")]
    if len(items) != 6:
        return None
    items[i] = f"{value:.6g}"
    return f"{m.group('head')}[{', '.join(items)}]{m.group('tail')}"


def _edit_in_place(lines: list, i: int, new: dict) -> tuple:
    """Replace entry i of the one-line 6-vectors ``added_mass:`` and ``damping: linear /
    quadratic`` in ``lines`` (edited in place, comments kept) with ``new``'s values. Returns
    (the keys written, the line number of ``damping:`` or None)."""
    done = set()
    in_damping = False
    damping_line = None
    for n, line in enumerate(lines):
        stripped = line.split("#", 1)[0].rstrip()
        if stripped and not line[0].isspace():
            in_damping = stripped.startswith("damping:")
            if in_damping:
                damping_line = n
            if stripped.startswith("added_mass:"):
                edited = _set_flow_item(line, i, new["added_mass"])
                if edited is not None:
                    lines[n] = edited
                    done.add("added_mass")
        elif in_damping:
            m = _FLOW.match(line)
            if m and m.group("key") in ("linear", "quadratic") and m.group("key") in new:
                edited = _set_flow_item(line, i, new[m.group("key")])
                if edited is not None:
                    lines[n] = edited
                    done.add(m.group("key"))
    return done, damping_line


def _rewrite_with_yaml(text: str, i: int, new: dict) -> str:
    """The vehicle file ``text`` with ``new``'s diagonal entries i set, through PyYAML (for
    layouts the in-place edit cannot handle; comments are lost)."""
    raw = yaml.safe_load(text)
    for key in set(new):
        if key == "added_mass":
            target, sub = raw, "added_mass"
        else:
            target, sub = raw.setdefault("damping", {}), key
        val = target.get(sub, [0.0] * 6)
        if isinstance(val, list) and val and isinstance(val[0], list):
            val[i][i] = new[key]
        else:
            val = list(val) if isinstance(val, list) else [0.0] * 6
            val[i] = new[key]
        target[sub] = val
    return yaml.safe_dump(raw, sort_keys=False)


def write_vehicle(vehicle_in, out_path, dof: str, physical: dict, physical_std: dict,
                  *, terms=("linear", "quadratic"), source_note: str = "") -> list:
    """Copy ``vehicle_in`` (name or path) to ``out_path`` with DOF ``dof``'s added mass
    (m_eff - rigid term), linear and quadratic damping replaced (positive magnitudes).

    ``terms`` picks which damping entries are written (a dropped/insignificant term can be left
    as it is). Returns notes (clipping, comment loss).
    """
    from marine_sim.vehicle.file import load_vehicle

    i = dof_index(dof)
    veh = load_vehicle(vehicle_in)
    notes: list = []
    added = _clip(physical["mass_eff"] - rigid_term(veh.hull, dof),
                  physical_std.get("mass_eff", 0.0), f"{dof} added mass", notes)
    new = {"added_mass": added}
    if "linear" in terms:
        new["linear"] = _clip(physical["linear_damping"], physical_std.get("linear_damping", 0.0),
                              f"{dof} linear damping", notes)
    if "quadratic" in terms:
        new["quadratic"] = _clip(physical["quadratic_damping"],
                                 physical_std.get("quadratic_damping", 0.0),
                                 f"{dof} quadratic damping", notes)
    text = Path(veh.source).read_text()
    lines = text.splitlines()
    done, damping_line = _edit_in_place(lines, i, new)
    if ("quadratic" in new and "quadratic" not in done and damping_line is not None
            and "quadratic" not in (veh.raw.get("damping") or {})):
        q = [0.0] * 6
        q[i] = new["quadratic"]
        indent = "  "
        lines.insert(damping_line + 1, f"{indent}quadratic: [{', '.join(f'{v:.6g}' for v in q)}]")
        done.add("quadratic")
    if set(new) - done:
        notes.append("the vehicle file's added_mass/damping are not one-line 6-vectors: rewrote "
                     "the whole file with PyYAML, its comments are lost")
        out_text = _rewrite_with_yaml(text, i, new)
    else:
        header = (f"# {dof} added mass and damping identified by `marine-sim identify`"
                  f"{' from ' + source_note if source_note else ''}: "
                  + ", ".join(f"{k} = {v:.6g}" for k, v in new.items()))
        out_text = header + "\n" + "\n".join(lines) + ("\n" if text.endswith("\n") else "")
    out = Path(out_path)
    out.write_text(out_text)
    check = load_vehicle(out)
    got = {"added_mass": check.hull.added_mass[i, i], "linear": check.hull.linear_damping[i, i],
           "quadratic": check.hull.quadratic_damping[i, i]}
    for k, v in new.items():
        if not math.isclose(got[k], v, rel_tol=1e-5, abs_tol=1e-9):
            raise IdentificationError(f"{out}: writing {k} failed (reads back {got[k]}, "
                                      f"expected {v}); the file was left for inspection")
    return notes
