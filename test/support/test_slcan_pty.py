"""The slcan pty wire's bridge process goes with the process that made it, even when that one
is killed (no chance to close the wire) and a forked child of it still holds the bridge's
stdin open."""
from __future__ import annotations

import os
import signal
import subprocess
import sys

from support.timing import slack, wait_until

OWNER = r"""
import os, sys, time
sys.path.insert(0, sys.argv[1])
from support.slcan_pty import PtyWire
wire = PtyWire()
if os.fork() == 0:          # a child that outlives its parent with every fd inherited
    time.sleep(120)
    os._exit(0)
print(wire.bridge.pid, flush=True)
time.sleep(120)
"""


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with open(f"/proc/{pid}/stat") as f:               # a zombie waits only for its reaping
        return f.read().rsplit(")", 1)[1].split()[0] != "Z"


def test_the_bridge_exits_when_its_owner_is_killed():
    owner = subprocess.Popen([sys.executable, "-c", OWNER, os.path.dirname(os.path.dirname(
        os.path.abspath(__file__)))], stdout=subprocess.PIPE, text=True, start_new_session=True)
    try:
        bridge = int(owner.stdout.readline())
        assert _alive(bridge)
        owner.kill()
        owner.wait(slack(10))
        assert wait_until(lambda: not _alive(bridge), slack(5.0)), "the bridge outlived its owner"
    finally:
        try:
            os.killpg(owner.pid, signal.SIGKILL)     # the forked child (and the owner, on a
        except ProcessLookupError:                   # failed start)
            pass
        owner.wait(slack(10))
