"""argparse value types shared by the ``marine-sim`` subcommands."""
from __future__ import annotations

import argparse

import numpy as np


def comma_floats(n: int | None, what: str):
    """An argparse type: comma-separated finite numbers (exactly ``n`` of them unless None)."""
    def parse(text: str) -> np.ndarray:
        try:
            values = np.array([float(v) for v in text.split(",") if v.strip() != ""])
        except ValueError:
            raise argparse.ArgumentTypeError(f"{what}: expected comma-separated numbers, got "
                                             f"{text!r}") from None
        if n is not None and values.size != n:
            raise argparse.ArgumentTypeError(f"{what}: expected {n} comma-separated numbers, "
                                             f"got {values.size}")
        if not np.all(np.isfinite(values)):
            raise argparse.ArgumentTypeError(f"{what}: values must be finite")
        return values
    return parse
