"""Actuator cost inside the RK4 step: BlueROV2 Heavy, 8 dc-motor + propeller states.

Times (jitted, per call): the actuator kernel alone (voltage mode, 8 thrusters), the whole
vehicle derivative with and without thrusters, and a full RK4 step; plus allocate().
Run: .venv/bin/python bench/bench_actuators.py
"""
import time

import numpy as np

from marine_sim.actuators import allocate
from marine_sim.actuators import kernel as K
from marine_sim.actuators import parse_actuators
from marine_sim.core.simulator import Simulator
from marine_sim.core.dynamics import WORK_SHAPE, derivative, rk4_steps
from marine_sim.vehicle.file import load_vehicle


def per_call(fn, n):
    fn(1)
    t0 = time.perf_counter()
    fn(n)
    return (time.perf_counter() - t0) / n


def main():
    veh = load_vehicle("bluerov2_heavy")
    act = veh.actuators
    m = act.n_thrusters
    modes = act.modes_array("voltage")
    state = np.full(m, 30.0)
    cmd = np.full(m, 8.0)
    nu = np.array([0.3, 0.1, 0.05, 0.01, 0.02, 0.03])
    tau = np.zeros(6)
    dot = np.zeros(m)

    from marine_sim.jit import jit

    @jit
    def loop_act(thr, fin, modes, state, cmd, nu, tau, dot, n):
        for _ in range(n):
            K.actuator_derivative(thr, fin, modes, state, cmd, nu, 1025.0, tau, dot)

    t_act = per_call(lambda n: loop_act(act.thr_table, act.fin_table, modes, state, cmd, nu,
                                        tau, dot, n), 200000)
    sim = Simulator(veh, integration_step=1e-3)
    sim.reset(nu=nu)
    sim.set_thruster_commands(cmd, "voltage")
    x = sim.state_vector
    u = sim.input_vector
    xdot = np.empty_like(x)

    @jit
    def loop_der(x, u, mats, hv, ev, thr, fin, modes, xdot, n):
        work = np.empty(WORK_SHAPE)
        for _ in range(n):
            derivative(x, u, mats, hv, ev, thr, fin, modes, xdot, work)

    ka = sim.kernel_args
    args = (ka.hull_matrices, ka.hull_values, ka.environment)
    t_full = per_call(lambda n: loop_der(x, u, *ka, xdot, n), 100000)
    empty = parse_actuators({}, "none")
    x0 = x[:13].copy()
    u0 = u[:6].copy()
    t_hull = per_call(lambda n: loop_der(x0, u0, *args, empty.thr_table, empty.fin_table,
                                         np.zeros(0, dtype=np.int64), np.empty(13), n), 100000)
    xs = x.copy()
    t_step = per_call(lambda n: rk4_steps(xs, u, *ka, 1e-3, n), 20000)
    t_alloc = per_call(lambda n: [allocate(act, [10, 5, 20, 0, 0, 1], mode="pwm")
                                  for _ in range(n)], 200)
    print(f"actuator_derivative, 8 T200 dc motors (voltage): {t_act * 1e6:8.3f} us")
    print(f"vehicle derivative, hull only:                  {t_hull * 1e6:8.3f} us")
    print(f"vehicle derivative, hull + 8 thrusters:         {t_full * 1e6:8.3f} us")
    print(f"RK4 step (4 derivatives), with thrusters:       {t_step * 1e6:8.3f} us")
    print(f"allocate() BlueROV2 Heavy, pwm:                 {t_alloc * 1e3:8.3f} ms")


if __name__ == "__main__":
    main()
