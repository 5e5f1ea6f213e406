"""One sample of a campaign: its seed, its draws, its vehicle and environment, its metrics.

Sample i of a campaign with seed s draws from ``numpy.random.default_rng(sample_seed(s, i))``,
a function of (s, i) only: no state is shared between samples, so the numbers do not depend
on how samples are chunked, on how many workers run them or on the order they finish.
Within a sample the draws are taken in spec order (parameters, environment, initial, then
each identified block), every draw consuming its random numbers even when its spread is zero,
so a zero-spread draw returns its mean exactly.
"""
from __future__ import annotations

import copy
import math

import numpy as np

from marine_sim.campaign.spec import INITIAL_KEYS, CampaignSpec, assign, split_key
from marine_sim.constants import WATER_DENSITY


NON_FINITE = ("NonFiniteStateError: the state became non-finite (likely a drawn coefficient "
              "with a wrong sign, or too large an integration step)")


def sample_seed(seed: int, index: int) -> int:
    """The 63-bit seed of sample ``index`` (numpy SeedSequence of (seed, index))."""
    state = np.random.SeedSequence([seed, index]).generate_state(1, np.uint64)[0]
    return int(state >> np.uint64(1))


def grid_point(spec: CampaignSpec, index: int) -> dict:
    """The grid values of sample ``index``: samples [g * N, (g + 1) * N) share grid point g,
    the grids' values combined like nested loops (the first grid outermost)."""
    grids = [d for d in spec.draws if d.dist == "grid"]
    g = index // spec.samples
    out = {}
    for d in reversed(grids):
        values = d.args["values"]
        out[d.name] = values[g % len(values)]
        g //= len(values)
    return out


def draw(spec: CampaignSpec, index: int, seed: int | None = None) -> dict:
    """The drawn value of every draw of sample ``index``, by column name, in spec order
    (``seed``: its :func:`sample_seed`, when the caller has it already)."""
    if not 0 <= index < spec.total:
        raise IndexError(f"sample {index} is outside the campaign's {spec.total}")
    rng = np.random.default_rng(sample_seed(spec.seed, index) if seed is None else seed)
    grid = grid_point(spec, index)
    out = {}
    for d in spec.draws:
        a = d.args
        if d.dist == "fixed":
            out[d.name] = a["value"]
        elif d.dist == "normal":
            out[d.name] = a["mean"] + a["std"] * float(rng.standard_normal())
        elif d.dist == "uniform":
            out[d.name] = float(rng.uniform(a["low"], a["high"]))
        elif d.dist == "list":
            out[d.name] = a["values"][int(rng.integers(len(a["values"])))]
        else:
            out[d.name] = grid[d.name]
    for block in spec.correlated:
        cov = np.asarray(block.covariance, dtype=float)
        w, v = np.linalg.eigh(0.5 * (cov + cov.T))
        root = v * np.sqrt(np.clip(w, 0.0, None))   # cov = root root^T (semi-definite too)
        values = np.asarray(block.mean) + root @ rng.standard_normal(len(block.names))
        out.update(zip(block.names, (float(x) for x in values)))
    return out


def build(spec: CampaignSpec, values: dict, seed: int = 0):
    """(Vehicle, Environment, initial 12-vector) of one sample's drawn values; ``seed``: the
    sample's, for the phases of its waves and gusts."""
    from marine_sim.core.environment import Environment
    from marine_sim.core.restoring import rest_depth
    from marine_sim.core.waves import SeaState
    from marine_sim.core.wind import Wind

    env_kw = {"current_ned": [0.0] * 3, "disturbance_ned": [0.0] * 6}
    sea = {"waves": {}, "wind": {}}
    init, drawn = {}, {}
    for name, value in values.items():
        if name.startswith(("env.waves.", "env.wind.")):
            _, part, key = name.split(".")
            sea[part][key] = value
        elif name.startswith("env."):
            key = name[4:]
            if key == "water_density":
                env_kw["water_density"] = value
            else:
                field, idx = key[:-3], int(key[-2])
                env_kw[f"{field}_ned"][idx] = value
        elif name.startswith("init."):
            init[name[5:]] = value
        elif name.startswith("ap."):       # the autopilot's parameters, set in the autopilot
            continue
        else:
            drawn[name] = value
    vehicle = _vehicle(spec, drawn)
    env = Environment(water_density=env_kw.get("water_density", WATER_DENSITY),
                      current_ned=tuple(env_kw["current_ned"]),
                      disturbance_ned=tuple(env_kw["disturbance_ned"]),
                      waves=SeaState(**sea["waves"], seed=seed % 2 ** 32) if sea["waves"] else None,
                      wind=Wind(**sea["wind"], seed=(seed + 1) % 2 ** 32) if sea["wind"] else None)
    x0 = np.zeros(12)
    x0[2] = rest_depth(vehicle.hull, env.gravity, env.water_density)
    for i, key in enumerate(INITIAL_KEYS):
        if key in init:
            x0[i] = init[key]
    return vehicle, env, x0


_VEHICLES: dict = {}     # (spec digest, drawn vehicle values) -> Vehicle, the last 64
_CACHED = 64


def _vehicle(spec: CampaignSpec, drawn: dict):
    """The Vehicle of the spec's vehicle file with the drawn keys set; samples that drew the
    same values (none drawn, grid or list draws) share one parse (a Vehicle is immutable)."""
    from marine_sim.vehicle.file import parse_vehicle

    key = (spec.digest, tuple(sorted(drawn.items())))
    vehicle = _VEHICLES.get(key)
    if vehicle is None:
        raw = copy.deepcopy(spec.vehicle_raw)
        for name, value in drawn.items():
            assign(raw, split_key(name, spec.source), value)
        vehicle = parse_vehicle(raw, spec.vehicle)
        if len(_VEHICLES) >= _CACHED:
            _VEHICLES.pop(next(iter(_VEHICLES)))
        _VEHICLES[key] = vehicle
    return vehicle


def start(spec: CampaignSpec, index: int):
    """(row with sample, seed and the drawn values; a reset Simulator, or None with the row's
    ``error`` set when the draws make no valid vehicle)."""
    from marine_sim.core.simulator import Simulator
    from marine_sim.errors import MarineSimError

    row, values = _drawn_row(spec, index)
    try:
        vehicle, env, x0 = build(spec, values, row["seed"])
        sim = Simulator(vehicle, environment=env, integration_step=spec.integration_step)
        sim.reset(position=x0[0:3], euler=x0[3:6], nu=x0[6:12])
    except (MarineSimError, ValueError) as exc:
        row["error"] = f"{type(exc).__name__}: {exc}"
        return row, None
    return row, sim


def _drawn_row(spec: CampaignSpec, index: int) -> tuple:
    """(the row with sample, seed and the drawn values, error '', {column: drawn value})."""
    seed = sample_seed(spec.seed, index)
    values = draw(spec, index, seed)
    return {"sample": index, "seed": seed, **values, "error": ""}, values


def start_states(spec: CampaignSpec, indices) -> tuple:
    """What :func:`start` gives each sample, for the batch kernel and without a Simulator
    per sample: (rows, starts), starts[k] the sample's (Vehicle, Environment, kernel state x
    of its reset Simulator) or None with rows[k]'s ``error`` set. One Simulator per distinct
    vehicle and water density (a Vehicle is immutable; samples that drew no vehicle key share
    one) makes the checks its constructor makes; the state is its reset's
    (:func:`marine_sim.core.simulator.initial_state`: the same checks of the drawn pose)."""
    from marine_sim.core.simulator import Simulator, initial_state
    from marine_sim.errors import MarineSimError

    checked: dict = {}        # (id(vehicle), rho, g) -> its Simulator (keeps the vehicle alive)
    rows, starts = [], []
    for index in indices:
        row, values = _drawn_row(spec, index)
        rows.append(row)
        try:
            vehicle, env, x0 = build(spec, values, row["seed"])
            key = (id(vehicle), env.water_density, env.gravity)
            if key not in checked:
                checked[key] = Simulator(vehicle, environment=env,
                                         integration_step=spec.integration_step)
            act = vehicle.actuators
            x = initial_state(x0[0:3], x0[3:6], x0[6:12], act.n_thrusters + act.n_fins)
        except (MarineSimError, ValueError) as exc:
            row["error"] = f"{type(exc).__name__}: {exc}"
            starts.append(None)
            continue
        starts.append((vehicle, env, x))
    return rows, starts


def finish(spec: CampaignSpec, row: dict, traj, metrics: dict) -> dict:
    """The row completed with the metrics (nan where missing) and the kept track."""
    row.update({m: float(metrics.get(m, math.nan)) for m in spec.metrics})
    if spec.trajectories:
        keep = traj is not None and row["sample"] < spec.trajectories
        for col, data in (("track_t", traj.t if keep else None),
                          ("track_north", traj.eta[:, 0] if keep else None),
                          ("track_east", traj.eta[:, 1] if keep else None),
                          ("track_depth", traj.eta[:, 2] if keep else None),
                          ("track_yaw", traj.eta[:, 5] if keep else None)):
            row[col] = [] if data is None else [float(v) for v in data]
    return row


def run_sample(spec: CampaignSpec, index: int) -> dict:
    """The result row of sample ``index``: sample, seed, drawn values, metrics, error ('' when
    it ran; else the metrics are nan and ``error`` says why, e.g. a drawn damping < 0) and,
    for the first ``spec.trajectories`` samples, the track (track_t, track_north,
    track_east, track_depth, lists)."""
    from marine_sim.campaign.scenarios import run_scenario
    from marine_sim.errors import MarineSimError, NonFiniteStateError

    row, sim = start(spec, index)
    traj, metrics = None, {}
    if sim is not None:
        try:
            traj, metrics = run_scenario(sim, spec.scenario, spec.dt)
        except NonFiniteStateError:   # the batch kernel's words: rows equal on either path
            row["error"] = NON_FINITE
        except (MarineSimError, ValueError, FloatingPointError) as exc:
            traj, metrics = None, {}
            row["error"] = f"{type(exc).__name__}: {exc}"
    return finish(spec, row, traj, metrics)
