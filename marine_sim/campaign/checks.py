"""The campaign spec's error and its smallest checks, shared by the spec and the scenario
parsers (a module of their own, so neither imports the other)."""
from __future__ import annotations

import math

from marine_sim.errors import ConfigFileError


class SpecError(ConfigFileError):
    """A campaign spec is malformed: names the spec file, the dotted key and the fix."""


def check_mapping(value, key, source, required=(), optional=()) -> dict:
    from marine_sim import schema

    with schema.reading(SpecError):
        return dict(schema.check_keys(value, key, source, required=required, optional=optional))


def finite(value, key, source) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SpecError(source, key, f"must be a finite number, got {value!r}")
    return float(value)
