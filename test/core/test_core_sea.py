"""Vehicles in waves, wind and a varying current: the simulator's sea field end to end."""
import copy
import math

import numpy as np
import pytest

from marine_sim.core import waves as W
from marine_sim.core.environment import CurrentVariation, Environment
from marine_sim.core.simulator import Simulator
from marine_sim.core.waves import SeaState
from marine_sim.core.wind import Wind
from marine_sim.vehicle.file import load_vehicle, parse_vehicle

G = 9.81


def test_calm_environment_has_no_sea_field():
    sim = Simulator(load_vehicle("otter"), Environment())
    assert sim.sea is None and sim.wave_elevation == 0.0
    terms = sim.force_terms()
    assert np.all(terms["waves"] == 0.0) and np.all(terms["wind"] == 0.0)


def neutral_sphere():
    """A neutrally buoyant body without damping and restoring moments: (m + A) v_dot =
    (rho V + A) a = (m + A) a, so it accelerates with the water."""
    raw = copy.deepcopy(dict(load_vehicle("bluerov2_heavy").raw))
    raw["hydrostatics"] = {"buoyancy": 13.5 * G, "center_of_buoyancy": [0, 0, 0]}
    raw["damping"] = {"linear": [0] * 6}
    for k in ("thrusters", "sensors"):
        raw.pop(k, None)
    return parse_vehicle(raw, "neutral sphere")


def test_neutrally_buoyant_body_moves_with_the_water():
    sea = SeaState(hs=0.2, tp=6.0, spectrum="regular", direction=0.3)   # 0.1 m/s orbits
    sim = Simulator(neutral_sphere(), Environment(waves=sea))
    sim.reset(position=(0, 0, 5.0))
    start = sim.state.current_ned.copy()          # the water's velocity at t = 0
    for _ in range(40):
        sim.advance(0.1)
        st = sim.state
        over_ground = st.rotation @ st.nu[:3]
        # v_body(t) - v_body(0) = u_water(t) - u_water(0) (the body moves < 0.1 m: nearly the
        # same water; without the Froude-Krylov term the body would lag by half of it)
        assert np.allclose(over_ground - (st.current_ned - start), 0.0, atol=0.003)


def fluid_particle():
    """A neutrally buoyant body, CG = CB, isotropic added mass, no damping: with the water's
    material acceleration it is a fluid particle, (m + A) v_dot = (rho V + A) Du/Dt."""
    raw = copy.deepcopy(dict(neutral_sphere().raw))
    raw["added_mass"] = [10.0, 10.0, 10.0, 0.1, 0.1, 0.1]
    return parse_vehicle(raw, "fluid particle")


def test_a_body_riding_the_orbits_keeps_its_mean_depth_and_drifts_as_stokes():
    # Airy particle paths (deep water): no mean vertical drift, the Stokes drift w k a^2 e^{-2kd}
    # along the waves. The local acceleration du/dt alone, sampled along the orbit, has the mean
    # -k a^2 w^2 e^{-2kd} (down): 0.033 m/s^2 here, metres in a few periods. The update is
    # 1 ms: the field's hold over an update drifts by O(update) (4 cm in 15 s at 10 ms).
    a, tp, d = 0.5, 5.0, 2.0
    w = 2 * math.pi / tp
    k = w * w / G
    sim = Simulator(fluid_particle(), Environment(
        waves=SeaState(hs=2 * a, tp=tp, spectrum="regular"), wave_update_period=0.001))
    sim.reset(position=(0, 0, d))
    sim.set_state(nu=[*sim.state.current_ned, 0, 0, 0])   # heading north, with the water
    per_period = int(round(tp / 0.05))
    rows = []
    for _ in range(4 * per_period):
        sim.advance(0.05)
        rows.append(sim.state.position.copy())
    rows = np.array(rows)
    first, last = rows[:per_period].mean(axis=0), rows[-per_period:].mean(axis=0)
    assert abs(last[2] - first[2]) < 0.01
    stokes = w * k * a * a * math.exp(-2 * k * (first[2]))
    assert (last[0] - first[0]) / (3 * tp) == pytest.approx(stokes, rel=0.05)
    assert abs(last[1] - first[1]) < 1e-6


def rov_in_waves(depth, duration=18.0):
    veh = load_vehicle("bluerov2_heavy")
    sea = SeaState(hs=1.0, tp=6.0, spectrum="regular")
    sim = Simulator(veh, Environment(waves=sea))
    sim.reset(position=(0, 0, depth))
    w, b = veh.hull.weight_and_buoyancy(G, 1025.0)
    sim.set_body_wrench([0, 0, b - w, 0, 0, 0])     # trimmed neutral, as a depth hold would
    flow, speed = [], []
    for _ in range(int(duration / 0.05)):
        sim.advance(0.05)
        st = sim.state
        flow.append(st.current_ned.copy())
        speed.append(st.rotation @ st.nu[:3])
    return np.array(flow), np.array(speed), sim


def test_rov_feels_orbital_velocity_decaying_with_depth():
    k = (2 * math.pi / 6.0) ** 2 / G
    surface = 0.5 * 2 * math.pi / 6.0            # a w at the surface [m/s]
    flow2, speed2, sim = rov_in_waves(2.0)
    flow50, speed50, _ = rov_in_waves(50.0)
    half = len(flow2) // 3                         # past the start-up transient
    amp2 = 0.5 * (flow2[half:, 0].max() - flow2[half:, 0].min())
    amp50 = 0.5 * (flow50[half:, 0].max() - flow50[half:, 0].min())
    assert amp2 == pytest.approx(surface * math.exp(-k * 2.0), rel=0.08)
    assert amp50 == pytest.approx(surface * math.exp(-k * 50.0), rel=0.2)
    assert amp50 < 0.01 * surface
    # the hull is carried by it at 2 m (surge and heave over ground), not at 50 m
    move2 = np.std(speed2[half:, [0, 2]], axis=0)
    move50 = np.std(speed50[half:, [0, 2]], axis=0)
    assert np.all(move2 > 0.1) and np.all(move50 < 0.01 * move2 + 1e-3)
    # the IMU's source: nu_dot carries the wave-driven acceleration
    assert np.abs(sim.state.nu_dot[:3]).max() > 0.05


OTTER_SEA = Environment(
    waves=SeaState(hs=1.0, tp=5.0, spectrum="jonswap", direction=math.pi, seed=11),
    wind=Wind(speed=8.0, direction=0.0, seed=4))


def otter_run(env=OTTER_SEA, duration=60.0, dt=0.05):
    sim = Simulator(load_vehicle("otter"), env)
    sim.reset()
    rows = []
    for _ in range(int(duration / dt)):
        sim.advance(dt)
        st = sim.state
        rows.append([st.t, *st.position, *st.euler, sim.wave_elevation])
    return np.array(rows), sim


def test_otter_heaves_pitches_and_drifts_plausibly_and_reproducibly():
    rows, sim = otter_run(duration=40.0)
    again, _ = otter_run(duration=6.0)
    assert np.array_equal(rows[: len(again)], again)     # the same sea and wind, bit for bit
    steady = rows[rows[:, 0] > 10.0]
    heave, pitch, eta = -steady[:, 3], steady[:, 5], steady[:, 7]
    # waves of 39 m under a 2 m hull whose heave and pitch resonances (~0.8 s) lie far above
    # the waves' 5 s: it follows the surface. Heave ~ the elevation at the hull (Smith's
    # factor e^{-kT} ~ 0.97 on it), pitch ~ the wave slope along the hull
    assert np.std(heave) == pytest.approx(np.std(eta), rel=0.2)
    assert np.corrcoef(heave, eta)[0, 1] > 0.9
    c = W.realise(OTTER_SEA.waves)
    slope = math.sqrt(np.sum(0.5 * (c.amplitude * c.k) ** 2))
    assert 0.5 * slope < np.std(pitch) < 1.3 * slope
    assert np.std(steady[:, 4]) < 0.2 * np.std(pitch)           # head seas: little roll
    # wind of 8 m/s from the north pushes it south: X = 1/2 rho V^2 c_x A_F ~ 11 N against
    # the surge damping 77.6 N s/m ~ 0.14 m/s after its time constant (~1 s)
    drift = (rows[-1, 1] - rows[int(20 / 0.05), 1]) / (rows[-1, 0] - 20.0)
    assert -0.2 < drift < -0.07
    other, _ = otter_run(Environment(waves=SeaState(hs=1.0, tp=5.0, direction=math.pi,
                                                    seed=12), wind=OTTER_SEA.wind), 6.0)
    assert not np.array_equal(other[:, 3], rows[: len(other), 3])


def test_varying_current_and_profile_reach_the_vehicle():
    env = Environment(current_ned=(0.5, 0.0, 0.0), current_profile=((0.0, 1.0), (40.0, 0.2)),
                      current_variation=CurrentVariation(time_constant=20.0, speed_sigma=0.1,
                                                         direction_sigma=0.2,
                                                         speed_limits=(0.0, 1.0)))
    veh = load_vehicle("bluerov2_heavy")
    sim = Simulator(veh, env, seed=3)
    sim.reset(position=(0, 0, 20.0))
    assert np.allclose(sim.state.current_ned, [0.5 * 0.6, 0, 0])   # the profile at 20 m
    seen = []
    for _ in range(200):
        sim.advance(0.5)
        seen.append(np.linalg.norm(sim.state.current_ned[:2]))
    seen = np.array(seen)
    assert seen.max() <= 1.0 + 1e-9 and np.std(seen) > 0.01   # bounded, varying
    again = Simulator(veh, env, seed=3)
    again.reset(position=(0, 0, 20.0))
    for _ in range(200):
        again.advance(0.5)
    assert np.array_equal(again.state_vector, sim.state_vector)


def test_batch_refuses_a_sea_it_cannot_evaluate():
    from marine_sim.core.batch import pack_batch

    veh = load_vehicle("otter")
    with pytest.raises(ValueError, match="waves, wind or a varying current"):
        pack_batch([veh, veh], [Environment(), OTTER_SEA])


def test_simulator_batch_in_waves_and_wind_equals_the_vehicles_alone_bit_for_bit():
    from marine_sim.core.batch import SimulatorBatch
    from marine_sim.core.seabed import Seabed

    veh = load_vehicle("otter")
    envs = [OTTER_SEA,
            Environment(waves=SeaState(hs=0.8, tp=4.0, spreading=2.0, directions=3, seed=2),
                        current_ned=(0.3, 0.1, 0.0), seabed=Seabed(30.0),
                        current_variation=CurrentVariation(time_constant=20.0,
                                                           speed_sigma=0.1)),
            Environment(wind=Wind(speed=6.0, direction=1.0, seed=8))]

    def sims():
        out = []
        for i, env in enumerate(envs):
            s = Simulator(veh, env, seed=i)
            s.reset(position=(i, -i, 0.0))
            s.set_body_wrench([30.0 * (i + 1), 0, 0, 0, 0, 5.0])
            out.append(s)
        return out

    alone, together = sims(), sims()
    batch = SimulatorBatch(together)
    for _ in range(40):
        batch.advance(0.05)          # five sea updates a step
        for s in alone:
            s.advance(0.05)
    for a, b in zip(alone, together):
        assert np.array_equal(a.state_vector, b.state_vector) and a.time == b.time
        assert a.wave_elevation == b.wave_elevation
        assert np.array_equal(a.state.current_ned, b.state.current_ned)
    assert np.abs(together[0].state.position[2]).max() > 0.0   # they did move in the sea
