"""Real SITL binaries started by the simulator itself (ArduSub, one per campaign sample; the
SITL tests' ArduSub and PX4), ArduSub's instance slot, and a poll-driven MAVLink ground station.

* :func:`ardusub_binary`: the binary from ``MARINE_SIM_ARDUSUB_SITL`` (and the parameter file
  from ``MARINE_SIM_ARDUSUB_DEFAULTS``, optional), or one line saying what is missing;
* :class:`InstanceSlot`: an instance number N no other process on this machine holds: an
  exclusive ``flock`` on ``<lock dir>/ardusub-N.lock``, held while the slot is, and every port
  of ``-I N`` (:func:`marine_sim.autopilot.links.ardupilot_ports`) free on 127.0.0.1 when it is
  claimed. The kernel drops the lock when the holder dies, so a killed worker's slot is free
  again at once;
* :class:`SitlProcess`: any SITL binary (ArduSub, PX4) in its own process group, in its own
  working directory, and set to receive SIGKILL when the thread that started it dies (Linux
  ``PR_SET_PDEATHSIG``): a SIGKILLed worker or test run leaves no SITL behind.
  :meth:`SitlProcess.stop` kills the group (SIGTERM, SIGKILL after a grace period); an
  ``atexit`` sweep stops any still running. :class:`ArduSubProcess` is one of
  :func:`ardusub_argv`, ``ardusub --model JSON:127.0.0.1 -I N --speedup S --defaults ...``
  (its eeprom.bin is per working directory, so per sample);
* :class:`Gcs`: pymavlink on SITL's SERIAL0 (TCP 5760 + 10 N), driven by the caller's loop
  (:meth:`Gcs.drain` reads what has arrived, never blocks), so a sample runs in one thread:
  the JSON link's frames and the ground station's messages interleave on sim time.

Network: loopback only; the binary connects to our JSON port on 127.0.0.1 and listens on
127.0.0.1 ports of its instance.
"""
from __future__ import annotations

import atexit
import ctypes
import errno
import os
import signal
import socket
import subprocess
import tempfile
import time
from pathlib import Path

from marine_sim.autopilot.links import ardupilot_ports
from marine_sim.errors import MarineSimError

BINARY_VAR = "MARINE_SIM_ARDUSUB_SITL"
DEFAULTS_VAR = "MARINE_SIM_ARDUSUB_DEFAULTS"
LOCK_DIR_VAR = "MARINE_SIM_SITL_LOCK_DIR"
# ArduPilot's SITL home (Tools/autotest/locations.txt "CMAC"-style: lat, lon, alt [m], heading
# [deg]); the values of the repository's SITL tests
HOME = "33.810313,-118.393867,0,0"
MAX_INSTANCES = 64          # slots tried (instance 0 .. 63: ports up to 9632)
_PR_SET_PDEATHSIG = 1
_LIVE: set = set()


class SitlUnavailable(MarineSimError):
    """No usable SITL binary on this machine (the message is one line)."""


def ardusub_binary(environ=None) -> tuple:
    """(binary, defaults file or None) from ``MARINE_SIM_ARDUSUB_SITL`` /
    ``MARINE_SIM_ARDUSUB_DEFAULTS``; SitlUnavailable (one line, naming this host) when the
    variable is unset or names no executable or the defaults file is missing."""
    env = os.environ if environ is None else environ
    host = socket.gethostname()
    binary = env.get(BINARY_VAR, "")
    if not binary:
        raise SitlUnavailable(f"{BINARY_VAR} is not set on {host} (pid {os.getpid()}): no "
                              "ArduSub SITL binary to run (build one as docs/sitl-builds.md "
                              f"says, then export {BINARY_VAR}=<build>/sitl/bin/ardusub)")
    if not (os.path.isfile(binary) and os.access(binary, os.X_OK)):
        raise SitlUnavailable(f"{BINARY_VAR}={binary} on {host} is not an executable file")
    defaults = env.get(DEFAULTS_VAR, "") or None
    if defaults is not None and not os.path.isfile(defaults):
        raise SitlUnavailable(f"{DEFAULTS_VAR}={defaults} on {host} is not a file")
    return binary, defaults


def ports_free(instance: int) -> bool:
    """Every port of ArduPilot SITL ``-I instance`` can be bound on 127.0.0.1 now."""
    for proto, port in ardupilot_ports(instance).values():
        kind = socket.SOCK_STREAM if proto == "tcp" else socket.SOCK_DGRAM
        with socket.socket(socket.AF_INET, kind) as s:
            if kind == socket.SOCK_STREAM:     # as SITL binds its listeners
                s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            try:
                s.bind(("127.0.0.1", port))
            except OSError:
                return False
    return True


def lock_dir() -> Path:
    """Where the slot locks live: ``MARINE_SIM_SITL_LOCK_DIR``, else the temp folder."""
    return Path(os.environ.get(LOCK_DIR_VAR) or tempfile.gettempdir()) / "marine_sim_sitl"


class InstanceSlot:
    """An exclusive SITL instance number for this process (module docstring):
    ``InstanceSlot.claim()``; ``.instance``; ``.release()`` (also on garbage collection and
    at process exit, by the kernel)."""

    def __init__(self, instance: int, fd: int, path: Path):
        self.instance, self._fd, self.path = instance, fd, path

    @classmethod
    def claim(cls, first: int = 0, count: int = MAX_INSTANCES, folder=None) -> "InstanceSlot":
        """The lowest free instance in [first, first + count); MarineSimError when none is."""
        import fcntl

        folder = Path(folder) if folder is not None else lock_dir()
        folder.mkdir(parents=True, exist_ok=True)
        for n in range(first, first + count):
            path = folder / f"ardusub-{n}.lock"
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as exc:
                os.close(fd)
                if exc.errno in (errno.EWOULDBLOCK, errno.EACCES):
                    continue
                raise
            if ports_free(n):
                os.ftruncate(fd, 0)
                os.write(fd, f"{os.getpid()}\n".encode())
                return cls(n, fd, path)
            os.close(fd)          # another program holds a port of this instance
        raise MarineSimError(f"no free ArduSub SITL instance in {first}..{first + count - 1} "
                             f"(locks in {folder}, ports of ardupilot_ports(N) on 127.0.0.1)")

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)     # closing drops the flock
            self._fd = None

    def __del__(self):
        self.release()


def _die_with_parent() -> None:        # in the child, before exec
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):
        pass
    if os.getppid() == 1:              # the parent already died between fork and prctl
        os._exit(1)


def ardusub_argv(binary, instance: int = 0, speedup: float = 1.0, defaults=()) -> list:
    """ArduSub SITL's command line: JSON physics from 127.0.0.1 (UDP 9002 + 10 N for instance
    N, :func:`marine_sim.autopilot.links.ardupilot_ports`), the SITL home :data:`HOME`,
    ``speedup`` times the wall clock, ``defaults`` parameter files (empty names dropped; joined
    with commas as ``--defaults`` takes them)."""
    argv = [str(binary), "--model", "JSON:127.0.0.1", "--home", HOME, f"-I{int(instance)}",
            "--speedup", f"{float(speedup):g}"]
    files = [str(f) for f in defaults if f]
    return argv + (["--defaults", ",".join(files)] if files else [])


class SitlProcess:
    """One SITL binary: ``SitlProcess(name, argv, cwd, env=None)`` runs ``argv`` in ``cwd``
    (created) with this process's environment plus ``env``, output to ``cwd/<name>.log``, in
    its own process group, set to die with the thread that started it (module docstring)."""

    def __init__(self, name: str, argv, cwd, env=None):
        self.name, self.workdir = name, Path(cwd)
        self.workdir.mkdir(parents=True, exist_ok=True)
        self.log = self.workdir / f"{name}.log"
        self.argv = [str(a) for a in argv]
        with open(self.log, "wb") as log:
            self.proc = subprocess.Popen(self.argv, cwd=self.workdir, stdin=subprocess.DEVNULL,
                                         env=None if env is None else {**os.environ, **env},
                                         stdout=log, stderr=subprocess.STDOUT,
                                         start_new_session=True, preexec_fn=_die_with_parent)
        _LIVE.add(self)

    @property
    def pid(self) -> int:
        return self.proc.pid

    def alive(self) -> bool:
        return self.proc.poll() is None

    @property
    def returncode(self):
        return self.proc.poll()

    def stop(self, grace: float = 2.0) -> None:
        """SIGTERM to its process group, SIGKILL after ``grace`` s; idempotent."""
        for sig, wait in ((signal.SIGTERM, grace), (signal.SIGKILL, 5.0)):
            if not self.alive():
                break
            try:
                os.killpg(self.proc.pid, sig)
            except ProcessLookupError:
                break
            try:
                self.proc.wait(wait)
            except subprocess.TimeoutExpired:
                continue
        try:                    # what else the group still holds (none expected)
            os.killpg(self.proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        _LIVE.discard(self)

    def tail(self, n: int = 5, sep: str = " | ") -> str:
        """The last ``n`` non-blank lines of its output, joined with ``sep``."""
        try:
            lines = self.log.read_text(errors="replace").splitlines()
        except OSError:
            return ""
        return sep.join(line.strip() for line in lines[-n:] if line.strip())


class ArduSubProcess(SitlProcess):
    """One ArduSub SITL: ``ArduSubProcess(binary, instance, workdir, speedup, defaults)``
    (:func:`ardusub_argv`); output to ``workdir/ardusub.log``."""

    def __init__(self, binary: str, instance: int, workdir, speedup: float = 1.0,
                 defaults=()):
        super().__init__("ardusub", ardusub_argv(binary, instance, speedup, defaults), workdir)


@atexit.register
def _sweep() -> None:
    for p in list(_LIVE):
        p.stop(grace=0.5)


# MAVLink numbers used (common.xml / ardupilotmega.xml)
MAV_CMD_DO_SET_MODE, MAV_CMD_COMPONENT_ARM_DISARM = 176, 400
ARM_FORCE = 21196                 # param2 of ARM_DISARM: skip the pre-arm checks
ARDUSUB_MODES = {"stabilize": 0, "acro": 1, "alt_hold": 2, "auto": 3, "guided": 4,
                 "circle": 7, "surface": 9, "poshold": 16, "manual": 19}
# SET_POSITION_TARGET_GLOBAL_INT type_mask: use the position only (ignore velocity,
# acceleration, yaw, yaw rate): ArduSub in ALT_HOLD then takes alt as the depth target
POSITION_ONLY = 0b110111111000
MAV_FRAME_GLOBAL_RELATIVE_ALT_INT = 6


def mavlink_connect(url: str, timeout: float = 30.0, alive=None):
    """A pymavlink connection as a ground station (system 255, component 190) to ``url``
    (``tcp:127.0.0.1:P`` or ``udpin:127.0.0.1:P``), retried every 0.1 s while SITL starts, for up
    to ``timeout`` s wall or until ``alive()`` says the binary exited: MarineSimError then."""
    from pymavlink import mavutil

    end = time.monotonic() + timeout
    while True:
        try:
            return mavutil.mavlink_connection(url, source_system=255, source_component=190,
                                              autoreconnect=False, retries=0)
        except OSError as exc:
            if time.monotonic() > end or (alive is not None and not alive()):
                raise MarineSimError(f"no MAVLink on {url} ({exc})") from None
            time.sleep(0.1)


class Gcs:
    """A ground station on SITL's SERIAL0 driven by the caller (module docstring):
    ``Gcs(port, timeout)`` connects (retrying while SITL starts, up to ``timeout`` s wall);
    :meth:`drain` reads every message waiting; ``heartbeat`` (the autopilot's last),
    ``params`` {name: value} from PARAM_VALUE, ``texts`` (STATUSTEXT)."""

    def __init__(self, port: int, timeout: float = 30.0, alive=None):
        self.m = mavlink_connect(f"tcp:127.0.0.1:{int(port)}", timeout, alive)
        self.heartbeat = None
        self.params: dict = {}
        self.texts: list = []
        self.last: dict = {}          # the last message of each type
        self.depths: list = []        # (autopilot time [s], its depth estimate [m, down])

    def drain(self, limit: int = 200) -> None:
        for _ in range(limit):
            try:
                msg = self.m.recv_match(blocking=False)
            except (OSError, ValueError):
                return
            if msg is None:
                return
            kind = msg.get_type()
            self.last[kind] = msg
            if kind == "GLOBAL_POSITION_INT":
                self.depths.append((msg.time_boot_ms * 1e-3, -msg.relative_alt * 1e-3))
            elif kind == "HEARTBEAT" and msg.get_srcComponent() == 1 and msg.type != 6:
                self.heartbeat = msg
            elif kind == "PARAM_VALUE":
                self.params[msg.param_id] = float(msg.param_value)
            elif kind == "STATUSTEXT":
                self.texts.append(msg.text)

    @property
    def armed(self) -> bool:
        return bool(self.heartbeat is not None and self.heartbeat.base_mode & 128)

    @property
    def mode(self):
        return None if self.heartbeat is None else int(self.heartbeat.custom_mode)

    def request_position(self, rate_hz: int = 10) -> None:
        """GLOBAL_POSITION_INT (the autopilot's position estimate) at ``rate_hz``
        (REQUEST_DATA_STREAM, MAV_DATA_STREAM_POSITION = 6)."""
        self.m.mav.request_data_stream_send(1, 1, 6, int(rate_hz), 1)

    def send_heartbeat(self) -> None:
        self.m.mav.heartbeat_send(6, 8, 0, 0, 4)          # GCS, no autopilot, active

    def sticks(self, x=0, y=0, z=500, r=0) -> None:
        """MANUAL_CONTROL to system 1 (ArduSub: z 500 = neutral throttle)."""
        self.m.mav.manual_control_send(1, int(x), int(y), int(z), int(r), 0)

    def param_set(self, name: str, value: float) -> None:
        self.m.mav.param_set_send(1, 1, name.encode(), float(value), 9)   # MAV_PARAM_TYPE_REAL32

    def set_mode(self, mode: int) -> None:
        self.m.mav.command_long_send(1, 1, MAV_CMD_DO_SET_MODE, 0, 1, int(mode), 0, 0, 0, 0, 0)

    def arm(self) -> None:
        self.m.mav.command_long_send(1, 1, MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, ARM_FORCE,
                                     0, 0, 0, 0, 0)

    def disarm(self) -> None:
        self.m.mav.command_long_send(1, 1, MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, ARM_FORCE,
                                     0, 0, 0, 0, 0)

    def depth_target(self, alt: float, boot_ms: int = 0) -> None:
        """ALT_HOLD's depth target: ``alt`` [m] up from the depth sensor's zero (negative
        under water), SET_POSITION_TARGET_GLOBAL_INT with the position only (ArduSub
        ``GCS_Mavlink.cpp``: in ALT_HOLD it sets ``pos_control.set_alt_target(alt * 100)``)."""
        self.m.mav.set_position_target_global_int_send(
            int(boot_ms), 1, 1, MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, POSITION_ONLY, 0, 0,
            float(alt), 0, 0, 0, 0, 0, 0, 0, 0)

    def close(self) -> None:
        try:
            self.m.close()
        except OSError:
            pass
