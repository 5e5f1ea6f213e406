"""The hardware sinks of a world file's ``hardware`` entries, for ``marine-sim world`` and the
world node."""
from __future__ import annotations


def open_world_sinks(world) -> tuple:
    """({name: opened sink, disarmed}, {name: its command rate [Hz]}); WorldFileError naming
    the entry for a bad hardware file (sinks opened so far are closed first)."""
    from marine_sim.backends import make_sink
    from marine_sim.backends.hardware import load_hardware
    from marine_sim.errors import MarineSimError, WorldFileError

    sinks, rates = {}, {}
    try:
        for entry in world.vehicles:
            if entry.hardware is None:
                continue
            try:
                hw = load_hardware(entry.hardware)
                if hw.vehicle != entry.vehicle.name:
                    raise MarineSimError(f"{hw.source} is for vehicle `{hw.vehicle}`, the "
                                         f"entry's vehicle is `{entry.vehicle.name}`")
                sink = make_sink(hw, entry.vehicle)
            except (OSError, MarineSimError, ValueError) as e:
                raise WorldFileError(world.source, f"{entry.key}.hardware", str(e)) from None
            sink.open()
            sinks[entry.name], rates[entry.name] = sink, hw.command_rate
    except Exception:
        for s in sinks.values():
            s.close()
        raise
    return sinks, rates
