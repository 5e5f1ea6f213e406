"""The simulator node's hardware backend (``backend:=can|mavlink``): the sink its runner
drives and the ``arm`` service.

:func:`make_sink` validates the hardware file once and raises
:class:`~marine_sim.ros.params.ParameterError` (exit 2) with the parameter named.
"""
from __future__ import annotations

import time


def make_sink(node, cfg, vehicle):
    """(sink, its update period in physics steps) for backend can | mavlink, else (None, 0).
    The sink is opened here and starts disarmed."""
    if cfg.backend == "sim":
        return None, 0
    from marine_sim.backends import make_sink as backend_sink
    from marine_sim.backends.hardware import load_hardware
    from marine_sim.errors import MarineSimError
    from marine_sim.ros.params import ParameterError
    from marine_sim.schema import counted

    try:
        hw = load_hardware(cfg.hardware)
        if hw.backend != cfg.backend:
            raise MarineSimError(f"{hw.source}: backend is {hw.backend}, the node's `backend` "
                                 f"is {cfg.backend}")
        sink = backend_sink(hw, vehicle)
    except (OSError, MarineSimError, ValueError) as e:
        raise ParameterError([f"`hardware` = {cfg.hardware!r}: {e}"]) from None
    sink.open()
    node.get_logger().info(
        f"backend {cfg.backend}: {hw.source}, {counted(len(hw.thrusters), 'thruster')} at "
        f"{hw.command_rate:g} Hz; DISARMED until the `arm` service is called")
    return sink, max(1, round(cfg.rate / hw.command_rate))


def on_arm(node, runner, request, response):
    """std_srvs/SetBool `arm`: arm (True) or disarm the sink; logged with the wall time."""
    sink = runner.sink
    sink.arm(bool(request.data))
    state = "ARMED" if sink.armed else "DISARMED"
    response.success = sink.armed == bool(request.data)
    response.message = (f"{state} via service `arm` at {time.strftime('%H:%M:%S')} wall, sim "
                        f"time {runner.t:.3f} s"
                        + ("" if response.success else f"; {sink.health()}"))
    node.get_logger().warning(response.message)
    return response
