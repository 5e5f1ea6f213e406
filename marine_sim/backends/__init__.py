"""Hardware backends: output sinks that drive real thrusters while the simulated vehicle runs.

``make_sink(hw, vehicle)`` builds the sink a hardware file asks for (:mod:`.hardware` loads
and validates the file): ``can`` -> :class:`~marine_sim.backends.can_sink.CanSink` (DroneCAN
or VESC), ``mavlink`` -> ``marine_sim.backends.mavlink_sink.MavlinkSink``. Imports are lazy so
that neither python-can nor pymavlink is needed to import the package.
"""
from __future__ import annotations

from marine_sim.errors import MarineSimError


def make_sink(hw, vehicle):
    """The :class:`~marine_sim.runtime.sink.OutputSink` for ``hw`` (a HardwareConfig) and
    ``vehicle`` (the loaded Vehicle it names). Not opened, not armed."""
    if vehicle.name != hw.vehicle and str(vehicle.source) != hw.vehicle_path:
        names = set(vehicle.actuators.thruster_names)
        missing = [ch.name for ch in hw.thrusters if ch.name not in names]
        if missing:
            raise MarineSimError(f"{hw.source}: vehicle: the file is for {hw.vehicle}, got "
                                 f"vehicle {vehicle.name} without thrusters {missing}")
    if hw.backend == "can":
        from marine_sim.backends.can_sink import CanSink
        return CanSink(hw, vehicle)
    if hw.backend == "mavlink":
        try:
            from marine_sim.backends.mavlink_sink import MavlinkSink
        except ImportError as exc:
            raise MarineSimError(f"{hw.source}: backend mavlink needs "
                                 f"marine_sim.backends.mavlink_sink ({exc})") from None
        return MavlinkSink(hw, vehicle)
    raise MarineSimError(f"{hw.source}: backend: unknown backend {hw.backend!r}")
