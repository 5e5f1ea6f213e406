"""Real autopilot SITL binaries in the test loop: start, talk to, and always stop them.

The binaries live outside the repository (built as docs/sitl-builds.md describes):

* ``MARINE_SIM_ARDUSUB_SITL`` = ``build/sitl/bin/ardusub`` of ArduSub 4.1-dev (+
  ``MARINE_SIM_ARDUSUB_DEFAULTS``, a parameter file: ``sub.parm`` + ``FRAME_CONFIG 2`` +
  ``ARMING_CHECK 0``); ``MARINE_SIM_ARDUSUB47_SITL`` (+ ``MARINE_SIM_ARDUSUB47_DEFAULTS``:
  that tree's ``sub.parm`` + the same two + ``SERVO8_FUNCTION 40``) the same for ArduSub
  4.7.0-dev: every ``ardusub`` test runs once per binary that is set;
* ``MARINE_SIM_PX4_SITL`` = ``build/px4_sitl_default/bin/px4`` of PX4 v1.11 (+
  ``MARINE_SIM_PX4_ROOT``, the source tree holding ``ROMFS/px4fmu_common``): the ``px4``
  fixture; ``MARINE_SIM_PX4_SITL_NEW`` (+ ``MARINE_SIM_PX4_ROOT_NEW``) a PX4 with control
  allocation (>= 1.14 line, airframe 1022 BlueROV2 Heavy): the ``px4_ca`` fixture.

Unset -> the tests are skipped and say which variable is missing.  Network: the tests run only
in a private network namespace that has nothing but loopback (``make sitl-test`` enters one
with ``unshare -n`` when it can), or when ``MARINE_SIM_SITL_ANY_NETWORK=1`` says the caller
accepts SITL's fixed ports on this machine's loopback.

Fixtures (reusable by other SITL tests):

* ``sitl``: ``sitl.start(name, argv, cwd, env=None)`` -> :class:`SitlProcess`; every process
  started through it is killed (its whole process group) when the test ends, pass or fail,
  and at interpreter exit if a test run dies;
* ``ardusub``: ``ardusub(workdir, speedup=1, instance=0)`` starts ArduSub (JSON physics on
  UDP 9002 of 127.0.0.1, MAVLink on TCP 5760; instance N: every port + 10 N) from an empty
  working directory; parametrized over the ArduSub binaries (``ardusub.version``: "4.1" or
  "4.7");
* ``px4``: ``px4(workdir, model="uuv_hippocampus")`` starts PX4 (TCP client of 4560; its GCS
  link sends from UDP 18570 to 14550); ``px4_ca``: the same for the newer PX4, model
  ``gazebo-classic_uuv_bluerov2_heavy`` (airframe 1022);
* ``serve``: ``serve(link, on_frame=None, real_time_factor=0)`` runs an autopilot link's
  ``serve`` in a thread until the test ends (:class:`Served`: ``.stop()``,
  ``.wait_sim_time(t, timeout)``, ``.trace`` of (t, N, E, D, roll, pitch, yaw));
* ``gcs``: ``gcs(Gcs.ardusub)`` / ``gcs(Gcs.px4)`` -> a connected :class:`Gcs` (pymavlink
  ground station: HEARTBEAT 1 Hz, MANUAL_CONTROL from ``sticks``, ``command``, ``arm``,
  ``disarm``, ``stream`` for setpoints), closed when the test ends.

The classes live in ``sitl_tools.py`` (importable from the tests), the process and ArduSub's
command line in ``marine_sim.autopilot.sitl``. Order that works: serve the
physics link first (ArduSub waits for a GCS on TCP 5760 before it sends a servo packet, then
needs an answer on UDP 9002 every frame; PX4 connects to TCP 4560 itself), then start the
binary, then connect the GCS. A MAVLink-sink test needs the same: an ArduPilotJsonLink served
on 9002 as ArduSub's physics, and the sink on one of ArduSub's TCP ports (5760 / 5762).
"""
from __future__ import annotations

import os
from pathlib import Path

import pytest

from sitl_tools import Gcs, Served, px4_argv  # noqa: F401  (Gcs: tests)

from marine_sim.autopilot.sitl import SitlProcess, ardusub_argv


def require_env(var: str) -> str:
    value = os.environ.get(var, "")
    if not value:
        pytest.skip(f"{var} is not set: no real SITL binary to run (build one as "
                    "docs/sitl-builds.md describes, then export {var}=<binary>)".format(var=var))
    if not os.access(value, os.X_OK):
        pytest.skip(f"{var}={value} is not an executable")
    return value


def require_private_network() -> None:
    """Only loopback here (a private namespace), or the caller accepts the host's loopback."""
    if os.environ.get("MARINE_SIM_SITL_ANY_NETWORK") == "1":
        return
    try:        # /proc/net/dev lists this process's network namespace (sysfs may not)
        with open("/proc/net/dev") as f:
            interfaces = {line.split(":")[0].strip() for line in f.readlines()[2:]}
    except OSError:
        interfaces = {"?"}
    if interfaces - {"lo"}:
        pytest.skip("SITL tests run in a private network namespace (`make sitl-test` enters one "
                    "with unshare -n as root), or set MARINE_SIM_SITL_ANY_NETWORK=1; this one "
                    f"has {sorted(interfaces)}")


class SitlRegistry:
    def __init__(self):
        self.started: list = []

    def start(self, name, argv, cwd, env=None) -> SitlProcess:
        p = SitlProcess(name, argv, cwd, env)
        self.started.append(p)
        return p

    def stop_all(self) -> None:
        for p in reversed(self.started):
            p.stop(grace=3.0)


@pytest.fixture
def sitl(request):
    reg = SitlRegistry()
    request.addfinalizer(reg.stop_all)
    return reg


# (id, binary variable, parameter-file variable): one run of every ArduSub test per binary
ARDUSUB_BINARIES = (("4.1", "MARINE_SIM_ARDUSUB_SITL", "MARINE_SIM_ARDUSUB_DEFAULTS"),
                    ("4.7", "MARINE_SIM_ARDUSUB47_SITL", "MARINE_SIM_ARDUSUB47_DEFAULTS"))


class ArduSubStarter:
    """``start(workdir, speedup=1, name="ardusub", instance=0)`` -> the started SitlProcess."""

    def __init__(self, sitl, version, binary, defaults):
        self.sitl, self.version, self.binary, self.defaults = sitl, version, binary, defaults

    def __call__(self, workdir, speedup: float = 1.0, name: str = "ardusub",
                 instance: int = 0) -> SitlProcess:
        return self.sitl.start(name, ardusub_argv(self.binary, instance, speedup,
                                                  (self.defaults,)), workdir)


@pytest.fixture(params=ARDUSUB_BINARIES, ids=[b[0] for b in ARDUSUB_BINARIES])
def ardusub(request, sitl):
    version, binary_var, defaults_var = request.param
    binary = require_env(binary_var)
    require_private_network()
    return ArduSubStarter(sitl, version, binary, os.environ.get(defaults_var, ""))


def _px4_starter(sitl, binary_var, root_var, default_model):
    binary = require_env(binary_var)
    require_private_network()
    root = os.environ.get(root_var) or str(Path(binary).parents[3])
    romfs = Path(root) / "ROMFS" / "px4fmu_common"
    if not romfs.is_dir():
        pytest.skip(f"no PX4 ROMFS at {romfs} (set {root_var} to the PX4 tree)")

    def start(workdir, model: str = default_model, name: str = "px4") -> SitlProcess:
        Path(workdir).mkdir(parents=True, exist_ok=True)
        return sitl.start(name, px4_argv(binary, root, workdir), workdir,
                          env={"PX4_SIM_MODEL": model})
    return start


@pytest.fixture
def px4(sitl):
    """PX4 v1.11 (HippoCampus fork): ``MARINE_SIM_PX4_SITL``."""
    return _px4_starter(sitl, "MARINE_SIM_PX4_SITL", "MARINE_SIM_PX4_ROOT", "uuv_hippocampus")


@pytest.fixture
def px4_ca(sitl):
    """A PX4 with control allocation (>= 1.14 line): ``MARINE_SIM_PX4_SITL_NEW``."""
    return _px4_starter(sitl, "MARINE_SIM_PX4_SITL_NEW", "MARINE_SIM_PX4_ROOT_NEW",
                        "gazebo-classic_uuv_bluerov2_heavy")


@pytest.fixture
def serve(request):
    made = []

    def start(link, on_frame=None, every: int = 1, real_time_factor: float = 0.0) -> Served:
        s = Served(link, on_frame, every, real_time_factor)
        made.append(s)
        return s
    request.addfinalizer(lambda: [s.stop() for s in made])
    return start


@pytest.fixture
def gcs(request):
    """``gcs(Gcs.ardusub)`` -> a connected Gcs, closed when the test ends."""
    made = []

    def connect(factory, **kw) -> Gcs:
        g = factory(**kw)
        made.append(g)
        return g
    request.addfinalizer(lambda: [g.close() for g in made])
    return connect
