"""An slcan wire between two processes on one machine, without kernel modules: two pty pairs
and a bridge process copying bytes between them (python-can's ``slcan`` interface on each
end). Used by the thruster-test CLI tests and the node's CAN backend tests."""
from __future__ import annotations

import os
import subprocess
import sys
import tty

BRIDGE = r"""
import os, select, sys
a, b, max_queued, parent = (int(v) for v in sys.argv[1:5])
pending = {a: bytearray(), b: bytearray()}              # bytes waiting to go out on fd
while True:
    ready, can_write, _ = select.select([a, b, 0], [fd for fd in pending if pending[fd]], [],
                                        0.5)
    # stdin closed: the test is done. A killed test process may leave a forked child holding
    # the pipe open, so its death is also seen by the parent pid changing
    if 0 in ready or os.getppid() != parent:
        break
    for fd in ready:
        try:
            data = os.read(fd, 65536)
        except OSError:
            continue
        out = pending[b if fd == a else a]
        out += data
        del out[:max(0, len(out) - max_queued)]
    for fd in can_write:
        try:
            del pending[fd][:os.write(fd, pending[fd])]
        except OSError:
            pass
"""


# [Hz] per ESC. Every slcan write waits (tcdrain) for the bridge process to take the bytes:
# at the simulator's default 50 Hz, 800 status frames/s kept a loaded test process so busy
# sending that the commands it had to receive queued up for seconds.
SLCAN_STATUS_RATE = 20.0


class PtyWire:
    """Two pty pairs; a bridge process copies every byte written on one slave to the other
    (its own process, so the test's threads never starve the wire). Like a CAN wire it never
    blocks a sender on a receiver: writes are non-blocking, and what a side does not read (it
    stopped, or exited) queues up to MAX_QUEUED bytes and is then dropped."""

    MAX_QUEUED = 1 << 20

    def __init__(self):
        self.masters, self.slaves = [], []
        for _ in range(2):
            master, slave = os.openpty()
            tty.setraw(slave)
            os.set_blocking(master, False)
            self.masters.append(master)
            self.slaves.append(slave)
        self.paths = [os.ttyname(s) for s in self.slaves]
        self.bridge = subprocess.Popen(
            [sys.executable, "-c", BRIDGE, *map(str, self.masters), str(self.MAX_QUEUED),
             str(os.getpid())],
            stdin=subprocess.PIPE, pass_fds=self.masters)

    def unplug(self, side: int = 0):
        """Pull the adapter at ``side``: the wire (bridge) goes and that side's master is
        closed, so the process on its slave gets EIO on every read and write, and the
        device can no longer be opened (as a USB adapter that is pulled)."""
        self.bridge.kill()
        self.bridge.wait()
        os.close(self.masters[side])
        self.masters[side] = None

    def close(self):
        if self.bridge.poll() is None:
            self.bridge.stdin.close()
            try:
                self.bridge.wait(timeout=2.0)
            except subprocess.TimeoutExpired:
                self.bridge.kill()
                self.bridge.wait()
        for fd in self.masters + self.slaves:
            if fd is not None:
                os.close(fd)
