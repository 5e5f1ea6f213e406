"""``marine-sim hil VEHICLE --autopilot px4|ardupilot``: serve an autopilot in lockstep and
print one status line a second (link state, frames/s, sim time, real-time factor, depth,
heading).  ``register(sub)`` adds the command to an argparse sub-parser set."""
from __future__ import annotations

import math
import sys
import time

from marine_sim.cli.args import comma_floats
from marine_sim.cli.entry import module_main
from marine_sim.constants import DEFAULT_INTEGRATION_STEP
from marine_sim.errors import MarineSimError


def register(sub) -> None:
    p = sub.add_parser("hil", help="autopilot in the loop: PX4 HIL (TCP) or ArduSub SITL JSON "
                       "(UDP), lockstep", description=__doc__)
    p.add_argument("vehicle", help="shipped vehicle name or YAML path (needs "
                   "config/autopilot/<name>.yaml)")
    p.add_argument("--autopilot", required=True, choices=("px4", "ardupilot"))
    p.add_argument("--port", type=int, default=None,
                   help="listen port on 127.0.0.1 (default: 4560 px4 / 9002 ardupilot, moved "
                   "by --instance)")
    p.add_argument("--instance", type=int, default=0, metavar="N",
                   help="the autopilot's SITL instance (ardupilot -I N: port +10 N; px4 -i N: "
                   "port + N; default 0)")
    p.add_argument("--duration", type=float, default=None, help="stop after this sim time [s]")
    p.add_argument("--seed", type=int, default=0, help="sensor-noise seed")
    p.add_argument("--seabed", type=float, default=math.inf, metavar="DEPTH",
                   help="flat seabed at this depth [m] below the surface (default: none)")
    p.add_argument("--current", type=comma_floats(3, "--current"), default=(0.0, 0.0, 0.0),
                   metavar="N,E,D", help="constant water current, NED [m/s] (default none)")
    p.add_argument("--map", default=None, help="channel-map YAML (default: the vehicle's "
                   "shipped map for this autopilot; each map states the airframe and autopilot "
                   "version it fits)")
    p.add_argument("--odometry-rate", type=float, default=0.0, metavar="HZ",
                   help="px4: also send ODOMETRY (true pose, for PX4's external-vision input, "
                        "which its UUV defaults fuse instead of GPS) at this rate [Hz] "
                        "(default 0: not sent)")
    p.add_argument("--px4-pressure", choices=("air_equivalent", "water"),
                   default="air_equivalent",
                   help="px4: HIL_SENSOR abs_pressure: air_equivalent (default: the air "
                        "pressure whose standard-atmosphere altitude is -depth, so PX4's baro "
                        "height is usable) | water (the physical pressure at the depth port)")
    p.set_defaults(func=run)


def run(args) -> int:
    import threading

    from marine_sim.autopilot.links import AUTOPILOT_RUNNER_RATE, LinkOptions, make_link
    from marine_sim.runtime.runner import Runner, RunnerConfig
    from marine_sim.vehicle.file import load_vehicle

    if not args.seabed > 0:
        raise MarineSimError(f"--seabed must be a depth > 0 m, got {args.seabed}")
    vehicle = load_vehicle(args.vehicle)
    # the same ROS-free runner as the node: its simulator (seabed, current), its start at
    # rest, and time that follows the autopilot's frames
    runner = Runner(vehicle, RunnerConfig(rate=AUTOPILOT_RUNNER_RATE,
                                          integration_step=DEFAULT_INTEGRATION_STEP,
                                          real_time_factor=0.0, seed=args.seed,
                                          seabed_depth=args.seabed,
                                          current=tuple(args.current)))
    link, cmap = make_link(args.autopilot, runner, LinkOptions(
        instance=args.instance, port=args.port, channel_map=args.map, seed=args.seed,
        odometry_rate=args.odometry_rate, px4_pressure=args.px4_pressure))
    plant = link.plant
    print(f"marine-sim hil: {plant.vehicle.name} for {args.autopilot} on "
          f"{link.address[0]}:{link.address[1]}; starts at rest, level, depth "
          f"{runner.start_pose[0][2]:.3f} m; channel map {cmap.source} (airframe "
          f"{cmap.airframe or '?'}{', PX4 ' + cmap.version if cmap.version else ''})",
          flush=True)
    reporter = StatusLine(link)
    try:   # the link serves in a thread; one status line a second here, frames or not
        stop = threading.Event()
        th = threading.Thread(target=link.serve, kwargs=dict(
            duration=args.duration, should_stop=stop.is_set,
            on_frame=lambda _link: runner.after_external_step(plant.taken)), daemon=True)
        th.start()
        try:
            while th.is_alive():
                th.join(1.0)
                reporter.print()
        finally:
            stop.set()
            th.join(2.0)
    except KeyboardInterrupt:
        pass
    finally:
        link.close()
    reporter.print()
    return 0


class StatusLine:
    def __init__(self, link):
        self.link = link
        self.t0 = self.last = time.monotonic()
        self.frames0, self.sim0 = 0, 0.0
        self.mismatch = ""

    def print(self) -> None:
        now = time.monotonic()
        st, plant = self.link.status, self.link.plant
        wall = max(now - self.last, 1e-9)
        fps = (st.frames - self.frames0) / wall
        if plant.t < self.sim0:       # the autopilot reconnected: sim time restarted at 0
            self.sim0 = 0.0
        rtf = (plant.t - self.sim0) / wall
        x = plant.sim.state_vector
        heading = math.degrees(plant.euler()[2]) % 360.0
        print(f"[{st.state:9s}] {fps:8.0f} frames/s  t {plant.t:9.3f} s  {rtf:6.1f}x  depth "
              f"{x[2]:7.3f} m  heading {heading:5.1f} deg  frames {st.frames} bad "
              f"{st.bad_packets} restarts {st.restarts}", flush=True)
        mismatch = getattr(st, "mismatch", "")
        if mismatch and mismatch != self.mismatch:
            print(f"REFUSED: {mismatch}", file=sys.stderr, flush=True)
        self.mismatch = mismatch
        self.last, self.frames0, self.sim0 = now, st.frames, plant.t


def main(argv=None) -> int:
    return module_main(register, "python -m marine_sim.cli.hil", argv, command="hil")


if __name__ == "__main__":
    sys.exit(main())
