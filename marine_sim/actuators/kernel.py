"""PLACEHOLDER by the lead so the core can run before the actuators helper lands its kernels.

The actuators helper owns this file and replaces it with the real kernels (same signatures).
"""
from marine_sim.core._jit import jit


@jit
def actuator_derivative(thr_table, fin_table, modes, act_state, command, nu_r, rho,
                        tau_out, act_dot_out):
    for i in range(act_dot_out.shape[0]):
        act_dot_out[i] = 0.0


@jit
def thruster_outputs(thr_table, modes, act_state, command, nu_r, rho, thrust_out, torque_out):
    for i in range(thrust_out.shape[0]):
        thrust_out[i] = 0.0
        torque_out[i] = 0.0
