"""ArduSub ALT_HOLD in waves: the real ArduSub SITL (JSON physics) holding the BlueROV2 Heavy's
depth under a stated sea, against what the orbital motion alone and the calm hold imply.

Needs MARINE_SIM_ARDUSUB_SITL (see conftest.py); `make sitl-test`. Figures in
docs/environment.md and docs/autopilots.md.
"""
import math

import numpy as np

from sitl_tools import Gcs

from marine_sim.autopilot import PlantConfig, SimPlant, load_channel_map
from marine_sim.autopilot.ardupilot_json import ArduPilotJsonLink
from marine_sim.core.environment import Environment
from marine_sim.core.simulator import Simulator
from marine_sim.core.waves import SeaState, realise
from marine_sim.vehicle.file import load_vehicle

ALT_HOLD = 2
FRAME_RATE = 1200                    # ArduSub SITL's SIM_RATE_HZ default
DEPTH = 4.0                          # start depth [m]; the buoyant Heavy rises to ~2 m by arming
SEA = Environment(waves=SeaState(hs=0.6, tp=5.0, spectrum="jonswap", gamma=3.3, seed=11))
CALM_STD = 0.05                      # the calm ALT_HOLD test's bound (SITL baro noise)


def orbit_sigma(depth: float) -> float:
    """sigma of a fluid particle's vertical excursion at ``depth`` [m]: sqrt(sum a^2/2 e^-2kd)."""
    c = realise(SEA.waves)
    return float(math.sqrt(np.sum(0.5 * c.amplitude ** 2 * np.exp(-2 * c.k * depth))))


def free_depth_sigma(vehicle, depth0: float, t0: float, t1: float) -> float:
    """The undriven Heavy trimmed neutral in the same sea, started at ``depth0`` [m]: its
    depth sigma over [t0, t1] s (what the orbital motion alone does to it)."""
    sim = Simulator(vehicle, SEA)
    sim.reset(position=(0.0, 0.0, depth0))
    w, b = vehicle.hull.weight_and_buoyancy(SEA.gravity, SEA.water_density)
    sim.set_body_wrench([0, 0, b - w, 0, 0, 0])
    depth = []
    while sim.time < t1:
        sim.advance(0.05)
        if sim.time >= t0:
            depth.append(sim.state.position[2])
    return float(np.std(depth))


def test_alt_hold_in_waves_holds_depth_within_the_orbital_motion(ardusub, serve, gcs,
                                                                 tmp_path):
    vehicle = load_vehicle("bluerov2_heavy")
    plant = SimPlant(vehicle, seed=1, config=PlantConfig(start_position=(0.0, 0.0, DEPTH),
                                                         environment=SEA))
    link = ArduPilotJsonLink(plant, load_channel_map("bluerov2_heavy", "ardupilot", vehicle),
                             port=9002)
    served = serve(link)
    ardusub(tmp_path / "ardusub", speedup=10)
    station = gcs(Gcs.ardusub)
    station.wait_heartbeat(60)
    served.wait_sim_time(45.0, timeout=180)     # the EKF uses GPS from about 40 s on
    station.sticks(0, 0, 500, 0)
    ack = station.arm()
    assert ack is not None and ack.result == 0, ack
    ack = station.command(176, 1, ALT_HOLD)
    assert ack is not None and ack.result == 0, ack
    station.wait(lambda: station.heartbeat.custom_mode == ALT_HOLD, 10, "ALT_HOLD")
    t0 = link.plant.t + 10.0
    served.wait_sim_time(t0 + 60.0, timeout=300)
    depth = np.array([s[3] for s in served.since(t0)])
    station.disarm()
    std = float(depth.std())
    free = free_depth_sigma(vehicle, float(depth.mean()), t0, t0 + 60.0)
    orbit = orbit_sigma(float(depth.mean()))
    print(f"\nArduSub ALT_HOLD in waves (JONSWAP Hs {SEA.waves.hs} m Tp {SEA.waves.tp} s) 60 s: "
          f"depth mean {depth.mean():.3f} m std {std:.4f} m; undriven {free:.4f} m; fluid "
          f"particle {orbit:.4f} m; drift {depth[-1] - depth[0]:+.3f} m ({len(depth)} frames)")
    assert len(depth) >= 60 * FRAME_RATE * 0.99
    assert 1.0 < depth.mean() < 5.0
    # the hold neither amplifies the waves' heave nor removes it below its calm noise floor
    assert std < math.hypot(free, CALM_STD) * 1.25
    assert std > 0.3 * free
