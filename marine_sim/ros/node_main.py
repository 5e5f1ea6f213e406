"""The nodes' console-script scaffolding: start-up, signals, shutdown (as ros2/examples' main()).

``node_main(prog, build, spin, args)`` installs the SIGINT/SIGTERM handler first (so a signal
during start-up, imports and JIT compile included, exits cleanly), initialises rclpy with our
own signal handling, builds the node, spins it and always closes it. Exit codes: 0 on
SIGINT/SIGTERM at any moment or at the end of the run; 2 when rcl refuses the arguments or the
node refuses its parameters (``ParameterError``, ``MarineSimError``, ``ValueError``: one line
naming the problem, no traceback); otherwise what ``spin`` returns. Our own handler, not
rclpy's: a flag the loops check (rclpy's could leave the process waiting in shutdown, seen as
a 10 s hang on SIGTERM under test). Outputs go neutral on every path: that is the node's
``stop`` and ``close``.

Nothing heavy is imported at module level.
"""
from __future__ import annotations

import signal
import sys
import threading

SPIN_PERIOD = 0.1   # [s wall] between checks of the stop flag while spinning


def node_main(prog: str, build, spin, args=None, hint: str = "") -> int:
    """Run one node process. ``build()`` -> the node (an object with ``stop()``, called from
    the signal handler, and ``close()``, called once at the end); ``spin(node, stop)`` -> the
    exit code, returning once the ``stop`` event is set (or on its own); ``hint`` follows
    "refusing to start" on a refused configuration."""
    stop = threading.Event()
    built: list = []

    def on_signal(signum, frame) -> None:
        stop.set()
        for node in built:
            node.stop()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from marine_sim.ros.params import init_ros

    if not init_ros(rclpy, args if args is not None else sys.argv, SignalHandlerOptions.NO,
                    prog):
        return 2
    node = None
    try:
        if stop.is_set():
            return 0
        from marine_sim.errors import MarineSimError
        from marine_sim.ros.params import ParameterError
        try:
            node = build()
        except (ParameterError, MarineSimError, ValueError) as e:
            if stop.is_set():
                return 0
            print(f"{prog}: {e}\n{prog}: refusing to start{hint}", file=sys.stderr, flush=True)
            return 2
        built.append(node)
        return 0 if stop.is_set() else spin(node, stop)
    finally:
        if node is not None:
            node.close()
        rclpy.try_shutdown()


def spin_until_stopped(nodes, stop) -> int:
    """Spin ``nodes`` (rclpy nodes) in this thread until ``stop`` is set (checked every
    SPIN_PERIOD) or rclpy shuts down; 0. An exception in a callback propagates."""
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    executor = SingleThreadedExecutor()
    for n in nodes:
        executor.add_node(n)
    try:
        while not stop.is_set():
            executor.spin_once(timeout_sec=SPIN_PERIOD)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown(timeout_sec=2.0)
    return 0
