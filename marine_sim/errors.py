"""Exceptions raised by marine_sim; each names where the problem is and how to fix it."""
from __future__ import annotations


class MarineSimError(Exception):
    """Base class of all marine_sim errors."""


class ConfigFileError(MarineSimError, ValueError):
    """A data file (vehicle, hardware, autopilot channel map, campaign spec) is malformed.

    The message always names the file, the dotted key and what is wrong, e.g.
    ``config/uris.yaml: rigid_body.mass: must be > 0, got -30.0``. The subclasses say which
    kind of file it was; :func:`marine_sim.schema.reading` picks the one the validators raise.
    """

    def __init__(self, source: str, key: str, problem: str):
        self.source = str(source)
        self.key = key
        self.problem = problem
        where = f"{self.source}: {key}" if key else self.source
        super().__init__(f"{where}: {problem}")


class VehicleFileError(ConfigFileError):
    """A vehicle file (``config/<vehicle>.yaml``) is malformed."""


class HardwareFileError(ConfigFileError):
    """A hardware (rig) file (``config/hardware/*.yaml``) is malformed."""


class ChannelMapError(ConfigFileError):
    """An autopilot channel-map file (``config/autopilot/*.yaml``) is malformed or missing."""


class NonFiniteStateError(MarineSimError, FloatingPointError):
    """The integrated state became NaN/Inf; names vehicle, time and the offending term."""


class WorldFileError(ConfigFileError):
    """A world file (``config/worlds/*.yaml``: several vehicles in one environment) is
    malformed."""
