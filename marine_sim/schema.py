"""Small validators for the data files (vehicle, hardware, channel map, campaign spec), and
:func:`load_yaml`, the one YAML loader they are read with.

Every function takes the file (``source``) and the dotted key it is checking, and raises a
:class:`~marine_sim.errors.ConfigFileError` naming both plus what is wrong and how to fix it:
the subclass for the kind of file being read (:func:`reading`; a vehicle file when no loader
said otherwise, since the actuator and sensor sections are parsed on their own too).
"""
from __future__ import annotations

import contextlib
import contextvars
import difflib
import math
from pathlib import Path
from typing import Any, Iterable, Iterator, Mapping

import numpy as np

from marine_sim.errors import ConfigFileError, VehicleFileError

_FILE_ERROR: contextvars.ContextVar[type[ConfigFileError]] = contextvars.ContextVar(
    "marine_sim_file_error", default=VehicleFileError)


@contextlib.contextmanager
def reading(error: type[ConfigFileError]) -> Iterator[None]:
    """Inside it the validators raise ``error``: a loader says which kind of file it reads."""
    token = _FILE_ERROR.set(error)
    try:
        yield
    finally:
        _FILE_ERROR.reset(token)


def file_error(source: str, key: str, what: str) -> ConfigFileError:
    """The error for ``what`` is wrong at ``key`` of ``source``, of the kind being read."""
    return _FILE_ERROR.get()(source, key, what)


def closest(name: str, valid: Iterable[str]) -> str:
    """' (did you mean `x`?)' for the closest valid name, or '' when none is close."""
    match = difflib.get_close_matches(name, list(valid), n=1, cutoff=0.5)
    return f" (did you mean `{match[0]}`?)" if match else ""


def counted(n: int, noun: str) -> str:
    """'1 thruster', '4 thrusters', '0 fins': a count with its noun in the right number."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def check_keys(section: Any, key: str, source: str, *, required: Iterable[str] = (),
               optional: Iterable[str] = ()) -> Mapping[str, Any]:
    """Check that ``section`` is a mapping with all ``required`` keys and no unknown keys."""
    required, optional = list(required), list(optional)
    if not isinstance(section, Mapping):
        raise file_error(source, key or "<top level>",
                               f"must be a mapping of keys to values, got {type(section).__name__}")
    valid = required + optional
    for k in section:
        if k not in valid:
            raise file_error(source, join(key, str(k)),
                                   f"unknown key{closest(str(k), valid)}; valid keys here: "
                                   + ", ".join(valid))
    for k in required:
        if k not in section:
            raise file_error(source, join(key, k), "missing required key; add it "
                                   f"under `{key or 'the top level'}`")
    return section


def join(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix else key


def number(value: Any, key: str, source: str, *, minimum: float | None = None,
           maximum: float | None = None, strictly_positive: bool = False) -> float:
    """A finite float, optionally bounded."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise file_error(source, key, f"must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise file_error(source, key, f"must be finite, got {value!r}")
    if strictly_positive and v <= 0.0:
        raise file_error(source, key, f"must be > 0, got {v!r}")
    if minimum is not None and v < minimum:
        raise file_error(source, key, f"must be >= {minimum}, got {v!r}")
    if maximum is not None and v > maximum:
        raise file_error(source, key, f"must be <= {maximum}, got {v!r}")
    return v


def vector(value: Any, n: int, key: str, source: str, *, nonnegative: bool = False) -> np.ndarray:
    """A finite float vector of length ``n``."""
    arr = _array(value, key, source)
    if arr.shape != (n,):
        raise file_error(source, key, f"must be a list of {n} numbers, got shape "
                               f"{list(arr.shape)}")
    if nonnegative and np.any(arr < 0):
        raise file_error(source, key, "coefficients are positive magnitudes; got a "
                               f"negative entry in {arr.tolist()} (drop the SNAME minus sign)")
    return arr


def diag_or_matrix(value: Any, n: int, key: str, source: str, *,
                   nonnegative_diagonal: bool = True) -> np.ndarray:
    """An ``n``-vector (the diagonal) or an ``n``×``n`` matrix, returned as ``n``×``n``."""
    arr = _array(value, key, source)
    if arr.shape == (n,):
        mat = np.diag(arr)
    elif arr.shape == (n, n):
        mat = arr
    else:
        raise file_error(source, key, f"must be {n} values (the diagonal) or a {n}x{n} "
                               f"matrix, got shape {list(arr.shape)}")
    if nonnegative_diagonal and np.any(np.diag(mat) < 0):
        raise file_error(source, key, "coefficients are positive magnitudes; got a "
                               f"negative diagonal entry {np.diag(mat).tolist()} "
                               "(drop the SNAME minus sign)")
    return mat


def _array(value: Any, key: str, source: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise file_error(source, key, f"must be numbers, got {value!r}") from None
    if arr.dtype == object or not np.all(np.isfinite(arr)):
        raise file_error(source, key, f"must be finite numbers, got {value!r}")
    return arr


def string(value: Any, key: str, source: str, *, choices: Iterable[str] | None = None) -> str:
    if not isinstance(value, str) or not value:
        raise file_error(source, key, f"must be a non-empty string, got {value!r}")
    if choices is not None:
        choices = list(choices)
        if value not in choices:
            raise file_error(source, key, f"must be one of {', '.join(choices)}; got "
                                   f"{value!r}{closest(value, choices)}")
    return value


def boolean(value: Any, key: str, source: str) -> bool:
    if not isinstance(value, bool):
        raise file_error(source, key, f"must be true or false, got {value!r}")
    return value


def load_yaml(path) -> Any:
    """A YAML file's content; a syntax error raises the file kind's ConfigFileError naming the
    file, line and column (the one loader of every data file)."""
    import yaml

    source = str(path)
    try:
        return yaml.safe_load(Path(path).read_text())
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "?"
        raise file_error(source, "", f"not valid YAML ({where}): "
                               f"{getattr(exc, 'problem', exc)}") from None
