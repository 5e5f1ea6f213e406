"""Real SITL processes and their peers for test/sitl (fixtures in conftest.py) and
bench/bench_autopilot_sitl.py: the process and ArduSub's command line are the package's
(:class:`marine_sim.autopilot.sitl.SitlProcess`: own process group, always killed;
:func:`~marine_sim.autopilot.sitl.ardusub_argv`); here PX4's command line
(:func:`px4_argv`), :class:`Served` (a link serving in a thread), :class:`Gcs` (a threaded
pymavlink ground station), and a PX4 brought up on our HIL link (:func:`px4_bring_up`) and
restarted (:func:`restart_px4`)."""
from __future__ import annotations

import threading
import time
from pathlib import Path

from marine_sim.autopilot.links import ardupilot_ports
from marine_sim.autopilot.sitl import ARM_FORCE, MAV_CMD_COMPONENT_ARM_DISARM, mavlink_connect


def px4_argv(binary, root, workdir) -> list:
    """PX4 SITL from the tree ``root`` (its ROMFS/px4fmu_common start-up scripts), working
    directory ``workdir``; the model is the environment's PX4_SIM_MODEL."""
    romfs = Path(root) / "ROMFS" / "px4fmu_common"
    return [binary, "-d", romfs, "-s", "etc/init.d-posix/rcS", "-w", workdir]


class Served:
    """An autopilot link serving in a thread; ``trace`` samples the vehicle every frame
    (t, N, E, D, roll, pitch, yaw)."""

    def __init__(self, link, on_frame=None, every: int = 1, real_time_factor: float = 0.0):
        self.link, self.trace, self._stop = link, [], threading.Event()
        self._every, self._n, self._user = max(1, every), 0, on_frame
        # > 0: hold sim time to at most this multiple of wall time since the first frame (an
        # autopilot's wall-clock inputs, e.g. a GCS's 50 Hz sticks, then keep up)
        self.rtf, self._wall0 = float(real_time_factor), None
        self.thread = threading.Thread(target=link.serve, kwargs=dict(
            should_stop=self._stop.is_set, on_frame=self._frame), daemon=True)
        self.thread.start()

    def _frame(self, link) -> None:
        self._n += 1
        if self._n % self._every == 0:
            plant = link.plant
            x = plant.sim.state_vector
            self.trace.append((plant.t, float(x[0]), float(x[1]), float(x[2]), *plant.euler()))
        if self._user is not None:
            self._user(link)
        if self.rtf > 0:
            now = time.monotonic()
            if self._wall0 is None or link.plant.t < self._t0:
                self._wall0, self._t0 = now, link.plant.t
            ahead = (link.plant.t - self._t0) / self.rtf - (now - self._wall0)
            if ahead > 0:
                time.sleep(ahead)

    def wait_sim_time(self, t: float, timeout: float) -> None:
        """Block until the vehicle's sim time reaches ``t`` [s] (wall ``timeout`` s on a quiet
        machine, stretched by its load: a slow machine makes the test slow, not failing)."""
        from support.timing import slack
        timeout = slack(timeout)
        end = time.monotonic() + timeout
        while self.link.plant.t < t:
            if time.monotonic() > end:
                raise AssertionError(f"sim time {self.link.plant.t:.2f} s < {t} s after "
                                     f"{timeout} s wall; link {self.link.status}")
            time.sleep(0.02)

    def since(self, t0: float):
        return [s for s in self.trace if s[0] >= t0]

    def stop(self) -> None:
        self._stop.set()
        self.thread.join(5.0)
        self.link.close()


class Gcs:
    """A pymavlink ground station: HEARTBEAT at 1 Hz, MANUAL_CONTROL (target 1) at ``rate`` Hz
    once ``sticks`` are set; a receive thread keeps the last HEARTBEAT, the COMMAND_ACKs, the
    status texts and the last message of every type."""

    def __init__(self, url: str, rate: float = 20.0, timeout: float = 60.0, autopilot=3):
        from pymavlink import mavutil
        self.m = mavlink_connect(url, timeout)
        self.mavutil, self.rate, self.gcs_autopilot = mavutil, rate, autopilot
        self.sticks_xyzr = None
        self.stream = None          # callable(mav) sent with every stick message (setpoints)
        self.heartbeat = None
        self.acks, self.texts, self.last = [], [], {}
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._threads = [threading.Thread(target=f, daemon=True) for f in (self._rx, self._tx)]
        for t in self._threads:
            t.start()

    @classmethod
    def ardusub(cls, timeout=60.0) -> "Gcs":
        return cls(f"tcp:127.0.0.1:{ardupilot_ports(0)['mavlink'][1]}", rate=20.0,
                   timeout=timeout)

    @classmethod
    def px4(cls, timeout=60.0) -> "Gcs":
        return cls("udpin:127.0.0.1:14550", rate=50.0, timeout=timeout)

    def _rx(self) -> None:
        while not self._stop.is_set():
            try:
                msg = self.m.recv_match(blocking=True, timeout=0.2)
            except (OSError, ValueError):
                if self._stop.is_set():
                    return
                time.sleep(0.1)
                continue
            if msg is None:
                continue
            kind = msg.get_type()
            self.last[kind] = msg
            if kind == "HEARTBEAT" and msg.get_srcComponent() == 1:
                self.heartbeat = msg
            elif kind == "COMMAND_ACK":
                self.acks.append(msg)
            elif kind == "STATUSTEXT":
                self.texts.append(msg.text)

    def _tx(self) -> None:
        next_hb = 0.0
        while not self._stop.is_set():
            now = time.monotonic()
            with self._lock:
                if now >= next_hb:
                    self.m.mav.heartbeat_send(6, 8, 0, 0, 4)     # GCS, invalid autopilot
                    next_hb = now + 1.0
                if self.sticks_xyzr is not None:
                    x, y, z, r = self.sticks_xyzr
                    self.m.mav.manual_control_send(1, x, y, z, r, 0)
                if self.stream is not None:
                    self.stream(self.m.mav)
            time.sleep(1.0 / self.rate)

    def send(self, fn, *args) -> None:
        with self._lock:
            fn(*args)

    def sticks(self, x=0, y=0, z=500, r=0) -> None:
        """MANUAL_CONTROL x, y, z, r from now on (ArduSub: z 500 = neutral; PX4: z 0..1000)."""
        self.sticks_xyzr = (int(x), int(y), int(z), int(r))

    def wait_heartbeat(self, timeout=60.0):
        end = time.monotonic() + timeout
        while self.heartbeat is None:
            if time.monotonic() > end:
                raise AssertionError("no HEARTBEAT from the autopilot")
            time.sleep(0.05)
        return self.heartbeat

    def command(self, command, *params, timeout=5.0, tries=3):
        """COMMAND_LONG to system 1 / component 1; the matching COMMAND_ACK (or None)."""
        p = list(params) + [0.0] * (7 - len(params))
        for _ in range(tries):
            n = len(self.acks)
            self.send(self.m.mav.command_long_send, 1, 1, command, 0, *p)
            end = time.monotonic() + timeout / tries
            while time.monotonic() < end:
                for a in self.acks[n:]:
                    if a.command == command:
                        return a
                time.sleep(0.02)
        return None

    def arm(self, force=True):
        return self.command(MAV_CMD_COMPONENT_ARM_DISARM, 1, ARM_FORCE if force else 0)

    def disarm(self, force=True):
        return self.command(MAV_CMD_COMPONENT_ARM_DISARM, 0, ARM_FORCE if force else 0)

    def armed(self) -> bool:
        hb = self.heartbeat
        return bool(hb and hb.base_mode & 128)

    def wait(self, predicate, timeout, what) -> None:
        from support.timing import wait_until
        if not wait_until(predicate, timeout, step=0.05):
            raise AssertionError(f"timed out waiting for {what}; texts {self.texts[-8:]}")

    def close(self) -> None:
        self._stop.set()
        for t in self._threads:
            t.join(1.0)
        try:
            self.m.close()
        except OSError:
            pass


def px4_bring_up(vehicle, map_name: str, start_px4, serve, gcs, workdir, start, sticks,
                 heartbeat_timeout: float, odometry_rate: float = 0.0, rtf: float = 2.0,
                 before_serve=None):
    """Our PX4 HIL link over ``vehicle`` (at ``start`` NED [m], the shipped ``map_name`` map,
    TCP 4560) served at ``rtf`` x real time (so a GCS's wall-clock sticks keep up), PX4 started
    in ``workdir`` (``start_px4``: the conftest fixture), a GCS holding ``sticks`` once PX4
    sent its first HEARTBEAT. ``before_serve(link)``: called before the link serves (a
    recorder wrapping it). Returns (link, served, proc, station)."""
    from marine_sim.autopilot import PlantConfig, SimPlant, load_channel_map
    from marine_sim.autopilot.px4_hil import Px4HilLink

    plant = SimPlant(vehicle, seed=4, config=PlantConfig(start_position=start))
    link = Px4HilLink(plant, load_channel_map(map_name, "px4", vehicle), port=4560,
                      odometry_rate=odometry_rate)
    if before_serve is not None:
        before_serve(link)
    served = serve(link, real_time_factor=rtf)
    proc = start_px4(workdir)
    station = gcs(Gcs.px4)
    station.sticks(*sticks)
    station.wait_heartbeat(heartbeat_timeout)
    return link, served, proc, station


def restart_px4(link, served, proc, station, start_px4, workdir, timeout: float) -> int:
    """PX4 killed (its GCS closed first) and started again in ``workdir``: waits for the link
    to see the new connection and for 1 s of the new sim time (``timeout`` s each). Returns
    the frames the link had answered before."""
    answered = link.status.answered
    station.close()
    proc.stop(grace=3.0)
    start_px4(workdir, name="px4b")
    end = time.monotonic() + timeout
    while link.status.restarts < 1:
        assert time.monotonic() < end, "PX4 did not reconnect"
        time.sleep(0.05)
    served.wait_sim_time(1.0, timeout=timeout)
    return answered


def local_position_errors(station, link, count: int = 20, timeout: float = 20.0) -> list:
    """Up to ``count`` fresh LOCAL_POSITION_NED of PX4 (polled at 10 Hz for at most
    ``timeout`` wall s), each as |PX4's estimate - the true position| (N, E, D) [m]."""
    import numpy as np

    errors = []
    end = time.monotonic() + timeout
    while len(errors) < count and time.monotonic() < end:
        lp = station.last.get("LOCAL_POSITION_NED")
        if lp is not None:
            x = link.plant.sim.state_vector
            errors.append(np.abs([lp.x - x[0], lp.y - x[1], lp.z - x[2]]))
            station.last.pop("LOCAL_POSITION_NED", None)
        time.sleep(0.1)
    return errors
