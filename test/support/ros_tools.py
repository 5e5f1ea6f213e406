"""Helpers (no tests) for the ROS 2 tests: a spun test node and the simulator subprocess.

Waits are deadline-based (poll a condition up to a generous timeout), never sleeps used as
assertions.
"""
from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SIMULATOR = Path(sys.executable).parent / "simulator"

from support.timing import TIME_FACTOR, time_factor_now  # noqa: E402,F401


SPIN_ERRORS: list = []        # exceptions the test node's executor raised (RosHarness._spin)


def wait_for(pred, timeout=10.0, period=0.02, what="condition"):
    """Poll ``pred`` until true; ``timeout`` [s] is for a quiet machine and is stretched by
    TIME_FACTOR (measured once per run) or by the load when this wait starts, whichever is
    larger, so a machine that got busy during the run is slow, not failing."""
    factor = time_factor_now()
    timeout *= factor
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        v = pred()
        if v:
            return v
        time.sleep(period)
    spin = f"; the test node's executor raised {SPIN_ERRORS[-3:]}" if SPIN_ERRORS else ""
    raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what} (time factor "
                         f"{factor:.2f}{spin})")


def publish_until(publish, cond, timeout=10.0, period=0.1, what="the node to take the message"):
    """Call ``publish`` every ``period`` s until ``cond()`` is true (its value), for messages the
    test may repeat. A publisher that counts the node's subscription can still lose its first
    messages: DDS matches the two ends separately, and the node's volatile reader drops data
    from a writer it has not matched yet and never asks for it again. A test that counts exact
    receipts first makes the node show it hears the publisher, then counts."""
    def again():
        publish()
        return cond()
    return wait_for(again, timeout, period, what)


class Collector:
    """Stores (wall receive time, message) of one topic."""

    def __init__(self):
        self.items = []
        self.lock = threading.Lock()

    def __call__(self, msg):
        with self.lock:
            self.items.append((time.monotonic(), msg))

    def msgs(self):
        with self.lock:
            return [m for _, m in self.items]

    def times(self):
        with self.lock:
            return [t for t, _ in self.items]

    def last(self):
        with self.lock:
            return self.items[-1][1] if self.items else None

    def clear(self):
        with self.lock:
            self.items.clear()

    def __len__(self):
        with self.lock:
            return len(self.items)


class RosHarness:
    def __init__(self):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("marine_sim_test", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()
        self._subs = []

    def _spin(self):
        """Spin until closed. An exception from one wait (rclpy is not thread-safe when the
        test thread destroys a subscription the executor is waiting on, a window that load
        widens) is recorded and spinning goes on: a dead spin thread silently starved every
        later test of messages."""
        from rclpy.executors import ExternalShutdownException

        while not self._stop.is_set() and self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except ExternalShutdownException:
                break
            except Exception as exc:  # noqa: BLE001 - recorded, reported by wait_for
                SPIN_ERRORS.append(f"{type(exc).__name__}: {exc}")

    def subscribe(self, msg_type, topic, best_effort=True, latched=False):
        """Collect ``topic``; ``latched``: reliable + transient local, like a tf2 static
        listener, so a message published before discovery completed still arrives."""
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

        c = Collector()
        qos = QoSProfile(depth=200, reliability=ReliabilityPolicy.BEST_EFFORT
                         if best_effort and not latched else ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                         else DurabilityPolicy.VOLATILE)
        self._subs.append(self.node.create_subscription(msg_type, topic, c, qos))
        return c

    def unsubscribe_all(self):
        for s in self._subs:
            self.node.destroy_subscription(s)
        self._subs.clear()

    def publisher(self, msg_type, topic):
        return self.node.create_publisher(msg_type, topic, 10)

    def call(self, srv_type, name, request, timeout=10.0):
        cli = self.node.create_client(srv_type, name)
        try:
            wait_for(lambda: cli.service_is_ready(), timeout, what=f"service {name}")
            fut = cli.call_async(request)
            wait_for(fut.done, timeout, what=f"response of {name}")
            return fut.result()
        finally:
            self.node.destroy_client(cli)

    def close(self):
        self._stop.set()
        self.thread.join(2.0)
        self.executor.shutdown(timeout_sec=2.0)
        self.node.destroy_node()
        self.context.try_shutdown()


LIVE: list = []               # every SimProcess started in this run (stopped by reap_all)


def terminate(proc, timeout=10.0) -> int:
    """SIGTERM a node subprocess and wait (stretched by TIME_FACTOR); SIGKILL if it hangs, so a
    failed stop never leaves it running. Its return code."""
    proc.terminate()
    try:
        return proc.wait(timeout * TIME_FACTOR)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(5)
        raise


def reap_all() -> int:
    """Stop every SimProcess still running (a fixture or test that failed before its own stop);
    how many there were."""
    left = [p for p in LIVE if p.alive()]
    for p in left:
        p.stop(timeout=5.0)
    LIVE.clear()
    return len(left)


class SimProcess:
    """The ``simulator`` console script as a subprocess; stderr collected for warnings.
    Registered in LIVE, so the run's reaper stops it on any path."""

    def __init__(self, *params, ns=None, extra=()):
        args = [str(SIMULATOR), "--ros-args"]
        for p in params:
            args += ["-p", p]
        if ns:
            args += ["-r", f"__ns:={ns}"]
        args += list(extra)
        # faulthandler: a node that hangs on stop dumps every thread's stack (SIGABRT) first
        env = dict(os.environ, PYTHONUNBUFFERED="1", RCUTILS_LOGGING_BUFFERED_STREAM="0",
                   PYTHONFAULTHANDLER="1")
        self.started = time.monotonic()      # [s] before the process exists: its sim time
        self.proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     env=env, cwd=str(ROOT), text=True)
        LIVE.append(self)
        self.lines = []
        self._t = threading.Thread(target=self._read, daemon=True)
        self._t.start()

    def _read(self):
        for line in self.proc.stdout:
            self.lines.append(line)

    def output(self):
        return "".join(self.lines)

    def alive(self):
        return self.proc.poll() is None

    def stop(self, timeout=10.0):
        import signal

        if self.alive():
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout * TIME_FACTOR)
            except subprocess.TimeoutExpired:
                self.proc.send_signal(signal.SIGABRT)
                try:
                    self.proc.wait(3)
                except subprocess.TimeoutExpired:
                    self.proc.kill()
                    self.proc.wait(5)
        self._t.join(2)
        return self.proc.returncode
