"""The identification package's error type."""
from __future__ import annotations

from marine_sim.errors import MarineSimError


class IdentificationError(MarineSimError, ValueError):
    """A log cannot be identified as it is.

    The message says what is wrong with the data (which rows / columns / DOF) and what
    experiment or preprocessing would fix it; no estimate is returned in that case.
    """
