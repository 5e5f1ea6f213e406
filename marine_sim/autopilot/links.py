"""The one factory of autopilot links, for ``marine-sim hil``, the simulator node and a world.

:func:`make_link` builds the plant over a runner (:class:`~marine_sim.autopilot.plant.SimPlant`
with ``runner=``: the runner steps its own simulator), loads the channel map and opens the
link on the port of :func:`port_for`: the autopilot's default port moved by its instance
number as the SITL binaries move theirs. ArduPilot ``-I N``: every port + 10 N
(ArduPilot ``libraries/AP_HAL_SITL/SITL_cmdline.cpp``, ``simulator_port_in += _instance * 10``,
commit a5aa963a77e9), the JSON physics port 9002 at instance 0; PX4 ``px4 -i N``:
``simulator_tcp_port=$((4560+px4_instance))`` (PX4-Autopilot
``ROMFS/px4fmu_common/init.d-posix/px4-rc.simulator``, commit c7a09d8ac636).
:func:`ardupilot_ports` lists every port an ArduPilot SITL ``-I N`` uses on 127.0.0.1 (the
same source: ``_base_port``, ``_rcin_port`` + 10 N), for a caller that starts the binary.
"""
from __future__ import annotations

from dataclasses import dataclass

AUTOPILOTS = ("px4", "ardupilot")
DEFAULT_PORT = {"px4": 4560, "ardupilot": 9002}
INSTANCE_STRIDE = {"px4": 1, "ardupilot": 10}
# [Hz] the step count of a runner that an autopilot clocks on its own (``marine-sim hil``, the
# campaign's autopilot scenarios). The physics follows the autopilot's frames
# (Runner.external_step); this rate only sets the steps the runner's events are counted in. An
# event of period T fires at the first frame where the frames' sum reaches a multiple of T,
# exactly, at any rate of which T is a whole number of steps: the node's 500 Hz default puts
# every event whose rate divides 500 Hz on the same frames.
AUTOPILOT_RUNNER_RATE = 1000.0


def port_for(autopilot: str, instance: int = 0) -> int:
    """The 127.0.0.1 port the simulator listens on for ``autopilot`` instance N."""
    if autopilot not in DEFAULT_PORT:
        raise ValueError(f"unknown autopilot {autopilot!r}; use one of {', '.join(AUTOPILOTS)}")
    return DEFAULT_PORT[autopilot] + INSTANCE_STRIDE[autopilot] * int(instance)


# ArduPilot SITL at instance 0 (SITL_cmdline.cpp, commit a5aa963a77e9): (protocol, port, who
# binds it): the JSON physics (ours), SERIAL0..2 (MAVLink, TCP servers of SITL's, SERIAL0 the
# GCS port SITL waits on before it starts), the RC input
ARDUPILOT_SITL_PORTS = {"json": ("udp", DEFAULT_PORT["ardupilot"], "simulator"),
                        "mavlink": ("tcp", 5760, "sitl"), "serial1": ("tcp", 5762, "sitl"),
                        "serial2": ("tcp", 5763, "sitl"), "rc_in": ("udp", 5501, "sitl")}


def ardupilot_ports(instance: int = 0) -> dict:
    """{name: (protocol, port)} of ArduPilot SITL ``-I instance`` on 127.0.0.1 (json = the
    port of :func:`port_for`); ValueError for an instance whose ports leave 1..65535."""
    n = int(instance)
    out = {name: (proto, port + INSTANCE_STRIDE["ardupilot"] * n)
           for name, (proto, port, _who) in ARDUPILOT_SITL_PORTS.items()}
    if n < 0 or max(p for _, p in out.values()) > 65535:
        raise ValueError(f"ArduPilot SITL instance {n}: its ports leave 1..65535")
    return out


@dataclass(frozen=True)
class LinkOptions:
    """``port`` (None = :func:`port_for` of ``instance``); ``channel_map``: a map file or
    vehicle name (None = the vehicle's shipped map); PX4 only: ``odometry_rate`` [Hz] of
    ODOMETRY (0 = none), ``px4_pressure`` air_equivalent | water; ``seed`` for the models the
    runner's sensor suite lacks; ``water_temperature`` [deg C]."""

    instance: int = 0
    port: int | None = None
    channel_map: str | None = None
    odometry_rate: float = 0.0
    px4_pressure: str = "air_equivalent"
    seed: int | None = 0


def make_link(autopilot: str, runner, options: LinkOptions = LinkOptions()):
    """(link, its channel map) for ``autopilot`` px4 | ardupilot driving ``runner``'s vehicle.
    Raises ChannelMapError / ValueError for a bad map, OSError when the port is taken."""
    from marine_sim.autopilot.channel_map import load_channel_map
    from marine_sim.autopilot.plant import PlantConfig, SimPlant

    vehicle, rcfg = runner.vehicle, runner.cfg
    cmap = load_channel_map(options.channel_map or vehicle.name, autopilot, vehicle)
    plant = SimPlant(vehicle, seed=options.seed, runner=runner,
                     config=PlantConfig(start_position=runner.start_pose[0],
                                        integration_step=rcfg.integration_step,
                                        water_density=rcfg.water_density,
                                        gravity=rcfg.gravity,
                                        sensors=rcfg.sensors or None))
    port = port_for(autopilot, options.instance) if options.port is None else options.port
    if autopilot == "px4":
        from marine_sim.autopilot.px4_hil import Px4HilLink
        return Px4HilLink(plant, cmap, port=port, odometry_rate=options.odometry_rate,
                          pressure=options.px4_pressure), cmap
    if autopilot != "ardupilot":
        raise ValueError(f"unknown autopilot {autopilot!r}; use one of {', '.join(AUTOPILOTS)}")
    from marine_sim.autopilot.ardupilot_json import ArduPilotJsonLink
    return ArduPilotJsonLink(plant, cmap, port=port), cmap


def attach_world_links(world_runner) -> None:
    """A link for every world entry with an ``autopilot`` (instance and map from the world
    file; vehicle i's extra models seeded seed + i), attached to ``world_runner``. Raises
    WorldFileError naming the entry (a bad map, a port taken); links made so far are closed
    with the world."""
    from marine_sim.errors import MarineSimError, WorldFileError

    world, seed = world_runner.world, world_runner.cfg.seed
    for entry in world.vehicles:
        a = entry.autopilot
        if a is None:
            continue
        try:
            link, _ = make_link(a.type, world_runner.runners[entry.name], LinkOptions(
                instance=a.instance, channel_map=a.map,
                seed=None if seed is None else seed + entry.index))
        except (OSError, MarineSimError, ValueError) as e:
            raise WorldFileError(world.source, f"{entry.key}.autopilot", str(e)) from None
        try:
            world_runner.attach_link(entry.name, link)
        except (MarineSimError, KeyError) as e:
            link.close()
            raise WorldFileError(world.source, f"{entry.key}.autopilot", str(e)) from None
