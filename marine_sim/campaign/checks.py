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


def positive(value, key, source) -> float:
    """A finite number > 0 (SpecError naming ``key`` otherwise)."""
    v = finite(value, key, source)
    if v <= 0:
        raise SpecError(source, key, f"must be > 0, got {value!r}")
    return v


def metric_names(metrics, valid, kind: str, source) -> tuple:
    """The metric names a spec asks for (``metrics``: a non-empty list, each one of ``valid``,
    the metrics of scenario ``kind``) as a tuple; SpecError naming the first that is not."""
    if not isinstance(metrics, list) or not metrics:
        raise SpecError(source, "metrics", "must be a non-empty list of metric names")
    for i, m in enumerate(metrics):
        if m not in valid:
            from marine_sim.schema import closest

            raise SpecError(source, f"metrics[{i}]", f"{m!r} is not a metric of {kind}"
                            f"{closest(str(m), valid)}; valid: {', '.join(valid)}")
    return tuple(metrics)
