"""Campaigns (`marine-sim sweep`): spec validation, draws, manoeuvre metrics against hand
computations and closed forms, and bit-for-bit agreement with `marine-sim simulate`."""
from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from marine_sim.campaign import manoeuvres
from marine_sim.campaign.sample import draw, run_sample, sample_seed
from marine_sim.campaign.spec import SpecError, parse_spec
from support.timing import slack

CLI = [str(Path(sys.executable).with_name("marine-sim"))]
URIS_M_SURGE = 30.0 + 5.2112      # m + X_udot [kg] (config/uris.yaml)
URIS_XU = 16.5387                 # X_u [N s/m]
URIS_NR = 2.46106                 # N_r [N m s/rad]


def spec_of(**overrides):
    raw = {"vehicle": "uris", "samples": 1, "seed": 1, "dt": 0.1,
           "scenario": {"type": "command_script", "duration": 2.0,
                        "steps": [{"t": 0, "wrench": [10, 0, 0, 0, 0, 0]}]}}
    raw.update(overrides)
    return parse_spec(raw, "spec.yaml")


def nan_safe(rows):
    """Rows comparable with ==: nan (never equal to itself) as a marker string."""
    return [{k: "nan" if isinstance(v, float) and math.isnan(v) else v for k, v in r.items()}
            for r in rows]


# ------------------------------------------------------------------------------ spec errors
@pytest.mark.parametrize("overrides, key, words", [
    ({"sample": 3}, "sample", "did you mean `samples`"),
    ({"parameters": {"damping.linaer[0]": 1.0}}, "parameters.damping.linaer[0]",
     "did you mean `linear`"),
    ({"parameters": {"damping.linear[9]": 1.0}}, "parameters.damping.linear[9]", "no entry 9"),
    ({"parameters": {"damping.linear": 1.0}}, "parameters.damping.linear", "give an index"),
    ({"parameters": {"rigid_body.mass": {"dist": "gauss", "std": 1}}},
     "parameters.rigid_body.mass.dist", "unknown distribution"),
    ({"parameters": {"rigid_body.mass": {"dist": "normal"}}},
     "parameters.rigid_body.mass.std", "missing required key"),
    ({"parameters": {"rigid_body.mass": {"dist": "uniform", "low": 2, "high": 1}}},
     "parameters.rigid_body.mass.high", "must be >= low"),
    ({"environment": {"current": [0, 0]}}, "environment.current", "must list 3"),
    ({"initial": {"speed": 1}}, "initial.speed", "unknown key"),
    ({"scenario": {"type": "turning"}}, "scenario.type", "did you mean `turning_circle`"),
    ({"scenario": {"type": "turning_circle", "duration": 30}}, "scenario.steer",
     "missing required key"),
    ({"scenario": {"type": "stopping", "duration": 30, "approach": {"thrusters": [1, 2]}}},
     "scenario.approach.thrusters", "4 thrusters"),
    ({"metrics": ["advance"]}, "metrics[0]", "not a metric of command_script"),
    ({"samples": 0}, "samples", "integer >= 1"),
])
def test_a_bad_spec_names_its_key(overrides, key, words):
    with pytest.raises(SpecError) as err:
        spec_of(**overrides)
    assert err.value.key == key
    assert str(err.value).startswith(f"spec.yaml: {key}: ") and words in str(err.value)


def test_sweep_cli_reports_the_bad_key_and_exits_2(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump({"vehicle": "uris", "seeed": 1,
                                    "scenario": {"type": "stopping", "duration": 5}}))
    proc = subprocess.run(CLI + ["sweep", str(path), "--out", str(tmp_path / "r.parquet")],
                          capture_output=True, text=True, timeout=slack(120.0))
    assert proc.returncode == 2
    assert f"{path}: seeed: unknown key (did you mean `seed`?)" in proc.stderr
    assert proc.stderr.count("scenario") == 1          # each valid key listed once


# ------------------------------------------------------------------------------ draws
def test_draws_depend_on_seed_and_index_only_and_grids_nest():
    spec = spec_of(samples=2, seed=5, parameters={
        "damping.linear[0]": {"dist": "normal", "std": 1.0},
        "rigid_body.mass": {"dist": "grid", "values": [29, 31]},
        "added_mass[0]": {"dist": "grid", "values": [5, 6, 7]}})
    assert spec.total == 12
    assert draw(spec, 7) == draw(spec, 7)
    assert draw(spec, 7) != draw(spec, 6)
    # the normal draw of sample i is the first standard normal of its own generator
    z = np.random.default_rng(sample_seed(5, 7)).standard_normal()
    assert draw(spec, 7)["damping.linear[0]"] == 16.5387 + z      # mean: the file's value
    grid = [(draw(spec, i)["rigid_body.mass"], draw(spec, i)["added_mass[0]"])
            for i in range(0, 12, 2)]
    assert grid == [(29, 5), (29, 6), (29, 7), (31, 5), (31, 6), (31, 7)]
    assert sample_seed(5, 7) != sample_seed(7, 5)


def test_list_and_uniform_draws_stay_in_their_support():
    spec = spec_of(samples=400, parameters={
        "rigid_body.mass": {"dist": "list", "values": [29, 30, 31]},
        "added_mass[5]": {"dist": "uniform", "low": 1.2, "high": 1.8}})
    d = [draw(spec, i) for i in range(400)]
    assert {x["rigid_body.mass"] for x in d} == {29.0, 30.0, 31.0}
    u = np.array([x["added_mass[5]"] for x in d])
    assert u.min() >= 1.2 and u.max() < 1.8
    assert abs(u.mean() - 1.5) < 4 * 0.6 / math.sqrt(12 * 400)


def test_identified_covariance_gives_correlated_draws(tmp_path):
    """An `identify --json` result with a covariance: the drawn added mass (m_eff - m) and
    linear damping have that mean and covariance (within sampling error)."""
    cov = [[4.0, 1.2, 0.0, 0.0], [1.2, 0.81, 0.0, 0.0], [0, 0, 0, 0], [0, 0, 0, 0]]
    (tmp_path / "surge.json").write_text(json.dumps({
        "mass_eff": 36.0, "mass_eff_std": 2.0, "linear_damping": 17.0,
        "linear_damping_std": 0.9, "quadratic_damping": 0.0, "quadratic_damping_std": 0.0,
        "covariance": {"names": ["mass_eff", "linear_damping", "quadratic_damping", "bias"],
                       "matrix": cov}}))
    spec = parse_spec({"vehicle": "uris", "samples": 2000, "identified":
                       [{"file": "surge.json", "dof": "surge",
                         "terms": ["mass_eff", "linear_damping"]}],
                       "scenario": {"type": "stopping", "duration": 5}}, "s.yaml", tmp_path)
    x = np.array([[d["added_mass[0]"], d["damping.linear[0]"]]
                  for d in (draw(spec, i) for i in range(2000))])
    assert np.all(np.abs(x.mean(0) - [6.0, 17.0]) < 4 * np.sqrt(np.array([4.0, 0.81]) / 2000))
    corr = np.corrcoef(x.T)[0, 1]
    assert abs(corr - 1.2 / (2.0 * 0.9)) < 4 * (1 - 0.667 ** 2) / math.sqrt(2000)
    assert abs(x[:, 0].std() - 2.0) < 4 * 2.0 / math.sqrt(2 * 2000)


# ------------------------------------------------------------------------------ metrics
def circle(radius=10.0, speed=1.0, t_exec=5.0, duration=200.0, dt=0.01):
    """Straight north at `speed` until t_exec, then a starboard circle of `radius`."""
    t = np.arange(0.0, duration + dt / 2, dt)
    w = speed / radius
    s = np.clip(t - t_exec, 0.0, None)
    north = np.where(t < t_exec, speed * (t - t_exec), radius * np.sin(w * s))
    east = np.where(t < t_exec, 0.0, radius * (1.0 - np.cos(w * s)))
    psi = np.where(t < t_exec, 0.0, w * s)
    r = np.where(t < t_exec, 0.0, w)
    return t, north, east, np.angle(np.exp(1j * psi)), r


def test_turning_circle_metrics_of_a_circle():
    """Advance = transfer = R at 90 deg, tactical diameter 2R at 180 deg, r = U / R."""
    t, n, e, psi, r = circle()
    m = manoeuvres.turning_circle(t, n + 3.0, e - 2.0, psi, r, 5.0, 20.0)
    assert m["advance"] == pytest.approx(10.0, abs=1e-4)
    assert m["transfer"] == pytest.approx(10.0, abs=1e-4)
    assert m["tactical_diameter"] == pytest.approx(20.0, abs=1e-4)
    assert m["steady_turn_rate"] == pytest.approx(0.1)
    assert m["steady_diameter"] == pytest.approx(20.0, rel=1e-4)


def test_turning_circle_metrics_rotate_with_the_approach_heading():
    t, n, e, psi, r = circle()
    c, s = math.cos(2.0), math.sin(2.0)         # the same circle, approach heading 2 rad
    m = manoeuvres.turning_circle(t, c * n - s * e, s * n + c * e, psi + 2.0, r, 5.0, 20.0)
    assert (m["advance"], m["tactical_diameter"]) == pytest.approx((10.0, 20.0), abs=1e-4)


def test_a_turn_that_never_reaches_180_deg_has_no_tactical_diameter():
    t, n, e, psi, r = circle(duration=30.0)
    m = manoeuvres.turning_circle(t, n, e, psi, r, 5.0, 5.0)
    assert math.isnan(m["tactical_diameter"]) and m["advance"] == pytest.approx(10.0, abs=1e-4)


@pytest.mark.parametrize("length, passes", [(4.1, 1.0), (3.9, 0.0), (None, None)])
def test_imo_turning_criteria_on_a_circle(length, passes):
    """MSC.137(76) 5.3.1: advance <= 4.5 L, tactical diameter <= 5 L; R = 10 m gives 10, 20."""
    from marine_sim.campaign.open_loop import metrics
    from marine_sim.campaign.scenarios import Trajectory

    t, n, e, psi, r = circle()
    eta = np.column_stack([n, e, 0 * t, 0 * t, 0 * t, psi])
    nu = np.column_stack([0 * t] * 5 + [r])
    sc = {"type": "turning_circle", "approach_time": 5.0, "steady_window": 20.0,
          "length": length}
    got = metrics(sc, Trajectory(t, eta, nu))["imo_pass"]
    assert got == passes if passes is not None else math.isnan(got)


def test_zigzag_overshoots_of_a_sinusoidal_heading():
    """psi = A sin(w t) with reversals at |psi| = psi0: overshoots A - psi0, initial turning
    time asin(psi0/A)/w, first peak at pi/(2 w): time to check (ITTC: second execute to the
    peak) pi/(2 w) - t1."""
    a, w, psi0 = math.radians(15.0), 0.2, math.radians(10.0)
    t = np.arange(0.0, 60.0, 0.001)
    psi = a * np.sin(w * t)
    t1 = math.asin(psi0 / a) / w
    switches = [t1, math.pi / w + t1]
    m = manoeuvres.zigzag(t, psi, 0.0, switches, psi0)
    assert m["overshoot_1_deg"] == pytest.approx(5.0, abs=1e-4)
    assert m["overshoot_2_deg"] == pytest.approx(5.0, abs=1e-4)
    assert m["initial_turning_time"] == pytest.approx(t1)
    assert m["time_to_check"] == pytest.approx(math.pi / (2 * w) - t1, abs=1e-3)


def test_imo_zigzag_limits():
    """MSC.137(76) Annex 5.3.3: 10/10 limits from L/V, 20/20 first overshoot 25 deg; no
    limits for another pair of angles (a 10 deg rudder reversed at 20 deg is no IMO test)."""
    assert manoeuvres.imo_zigzag_limits(50.0, 10.0, 10, 10) == (10.0, 25.0)      # L/V = 5 s
    assert manoeuvres.imo_zigzag_limits(200.0, 10.0, 10, 10) == (15.0, 32.5)     # L/V = 20 s
    assert manoeuvres.imo_zigzag_limits(400.0, 10.0, 10, 10) == (20.0, 40.0)
    assert manoeuvres.imo_zigzag_limits(400.0, 10.0, 20, 20)[0] == 25.0
    for rudder, heading in ((10, 20), (20, 10), (15, 15)):
        assert all(math.isnan(v) for v in manoeuvres.imo_zigzag_limits(400.0, 10.0, rudder,
                                                                       heading))


def test_stopping_metrics_of_an_exponential_decay():
    """u = u0 exp(-t/T): reach T (u0 - us) and time T ln(u0/us) to the speed us."""
    tau, u0, us = 2.0, 1.5, 0.05
    t = np.arange(0.0, 30.0, 0.001)
    s = np.clip(t - 3.0, 0, None)
    north = np.where(t < 3.0, u0 * t, 3.0 * u0 + u0 * tau * (1 - np.exp(-s / tau)))
    m = manoeuvres.stopping(t, north, np.zeros_like(t), np.zeros_like(t), 3.0, us)
    assert m["track_reach"] == pytest.approx(tau * (u0 - us), rel=1e-4)
    assert m["stopping_time"] == pytest.approx(tau * math.log(u0 / us), rel=1e-4)
    assert m["lateral_deviation"] == 0.0


def test_step_response_of_a_second_order_system():
    """Underdamped unit step: overshoot exp(-pi zeta / sqrt(1 - zeta^2)); settles."""
    zeta, wn = 0.3, 2.0
    t = np.arange(0.0, 30.0, 1e-3)
    wd = wn * math.sqrt(1 - zeta ** 2)
    y = 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta ** 2)
                                      * np.sin(wd * t))
    m = manoeuvres.step_response(t, 2.0 + 3.0 * y, 0.0, 2.0, 5.0, 0.02)
    assert m["overshoot"] == pytest.approx(3.0 * math.exp(-math.pi * zeta
                                                          / math.sqrt(1 - zeta ** 2)), rel=1e-4)
    assert 0 < m["rise_time"] < m["settling_time"] < 4.0 / (zeta * wn) * 1.2
    assert abs(m["steady_error"]) < 1e-3


def test_station_and_pull_out_metrics():
    t = np.linspace(0.0, 10.0, 1001)
    m = manoeuvres.station_error(t, 3.0 + 0.0 * t, 4.0 * t / 10, (3.0, 0.0), 5.0, 3.0)
    assert m["max_error"] == pytest.approx(4.0) and m["final_error"] == pytest.approx(4.0)
    assert m["time_outside"] == pytest.approx(2.5, abs=0.02)        # 4 t / 10 > 3 for t > 7.5
    r = np.where(t < 4.0, 0.3, 0.3 * np.exp(-(t - 4.0)))
    p = manoeuvres.pull_out(t, r, 4.0, 1.0)
    assert p["turn_rate_at_release"] == pytest.approx(0.3)
    assert p["residual_ratio"] == pytest.approx(np.mean(np.exp(-(t[t >= 9.0] - 4.0))))


# ------------------------------------------------------------------------------ closed forms
def test_uris_stopping_follows_its_linear_surge_model():
    """URIS is linear in surge: from u0 with no thrust u = u0 exp(-t X_u / (m + X_udot))."""
    spec = spec_of(initial={"u": 1.0}, scenario={
        "type": "stopping", "duration": 20.0, "stop_speed": 0.05})
    row = run_sample(spec, 0)
    tau = URIS_M_SURGE / URIS_XU
    assert row["error"] == ""
    assert row["track_reach"] == pytest.approx(tau * (1.0 - 0.05), rel=1e-4)
    assert row["stopping_time"] == pytest.approx(tau * math.log(1.0 / 0.05), rel=1e-3)


def test_uris_turn_rate_is_the_nomoto_gain_times_the_yaw_moment():
    """Yaw of URIS is decoupled (X_udot = Y_vdot, CG at the origin): first-order Nomoto with
    K = 1 / N_r, so a yaw moment N gives the steady turn rate N / N_r."""
    spec = spec_of(initial={"u": 0.5}, scenario={
        "type": "turning_circle", "duration": 40.0, "approach_time": 2.0,
        "approach": {"wrench": [8.0, 0, 0, 0, 0, 0]},
        "steer": {"wrench": [0, 0, 0, 0, 0, 1.0]}, "rudder_deg": 35.0, "steady_window": 5.0})
    row = run_sample(spec, 0)
    assert row["steady_turn_rate"] == pytest.approx(math.radians(35.0) / URIS_NR, rel=1e-6)
    assert 0 < row["transfer"] < row["tactical_diameter"]


def test_linear_surge_steady_speed_spread_matches_the_propagated_damping():
    """u_ss = X / X_u with X_u ~ N(mu, s^2): to first order mean X/mu, std X s / mu^2."""
    x_force, mu, s, n = 10.0, URIS_XU, 1.0, 300
    spec = spec_of(samples=n, seed=11, integration_step=0.02,
                   parameters={"damping.linear[0]": {"dist": "normal", "mean": mu, "std": s}},
                   scenario={"type": "command_script", "duration": 40.0,
                             "steps": [{"t": 0, "wrench": [x_force, 0, 0, 0, 0, 0]}]},
                   metrics=["final_u"])
    rows = [run_sample(spec, i) for i in range(n)]
    u = np.array([r["final_u"] for r in rows])
    d = np.array([r["damping.linear[0]"] for r in rows])
    np.testing.assert_allclose(u, x_force / d, rtol=1e-6)   # steady: e^(-40 s / T) < 1e-6
    std_pred = x_force * s / mu ** 2
    mean_pred = x_force / mu * (1 + (s / mu) ** 2)                # second-order mean
    assert abs(u.mean() - mean_pred) < 3.5 * std_pred / math.sqrt(n)
    assert abs(u.std(ddof=1) - std_pred) < 3.5 * std_pred / math.sqrt(2 * (n - 1)) \
        + 2 * std_pred * (s / mu) ** 2


def test_zero_spread_equals_marine_sim_simulate_bit_for_bit(tmp_path):
    out = tmp_path / "run.csv"
    subprocess.run(CLI + ["simulate", "uris", "--duration", "8", "--dt", "0.1", "--wrench",
                          "10,0,2,0,0,0.3", "--out", str(out)], check=True, timeout=slack(120.0),
                   capture_output=True)
    rows = list(csv.reader(out.open()))
    last = dict(zip(rows[0], (float(v) for v in rows[-1])))
    spec = spec_of(parameters={"damping.linear[0]": {"dist": "normal", "std": 0.0},
                               "added_mass[5]": {"dist": "uniform", "low": 1.46414,
                                                 "high": 1.46414}},
                   environment={"current": [{"dist": "normal", "mean": 0, "std": 0}, 0, 0]},
                   scenario={"type": "command_script", "duration": 8.0,
                             "steps": [{"t": 0, "wrench": [10, 0, 2, 0, 0, 0.3]}]})
    row = run_sample(spec, 0)
    for key in ("x", "y", "z", "roll", "pitch", "yaw", "u", "v", "w", "p", "q", "r"):
        assert row[f"final_{key}"] == last[key], key


def test_identified_picks_the_method_of_a_both_result_and_uses_stds_without_covariance(
        tmp_path):
    one = {"mass_eff": 35.0, "mass_eff_std": 0.0, "linear_damping": 18.0,
           "linear_damping_std": 0.0}
    (tmp_path / "both.json").write_text(json.dumps({"direct": one, "integral": dict(
        one, linear_damping=16.0)}))
    raw = {"vehicle": "uris", "scenario": {"type": "stopping", "duration": 5},
           "identified": [{"file": "both.json", "dof": "surge", "method": "direct"}]}
    d = draw(parse_spec(raw, "s.yaml", tmp_path), 0)
    assert d == {"added_mass[0]": 35.0 - 30.0, "damping.linear[0]": 18.0}   # m_eff - m
    one.update(quadratic_damping=-0.1, quadratic_damping_std=0.3,   # not significant: left out
               significant={"gamma": True, "alpha": True, "beta": False})
    (tmp_path / "both.json").write_text(json.dumps({"direct": one}))
    assert set(draw(parse_spec(raw, "s.yaml", tmp_path), 0)) == {"added_mass[0]",
                                                                 "damping.linear[0]"}
    raw["identified"][0]["terms"] = ["bias"]
    with pytest.raises(SpecError, match=r"identified\[0\].terms: 'bias'"):
        parse_spec(raw, "s.yaml", tmp_path)


@pytest.mark.parametrize("scenario", [
    {"type": "turning_circle", "duration": 20.0, "approach_time": 2.0,
     "approach": {"thrusters": [6, 6, 0, 0]}, "steer": {"thrusters": [2, -2, 0, 0]}},
    {"type": "stopping", "duration": 15.0, "approach_time": 1.0,
     "approach": {"thrusters": [6, 6, 0, 0]}},
    {"type": "pull_out", "duration": 20.0, "turn_time": 8.0,
     "approach": {"wrench": [5, 0, 0, 0, 0, 0]}, "steer": {"wrench": [0, 0, 0, 0, 0, 1]}},
    {"type": "command_script", "duration": 10.0, "steps": [
        {"t": 0, "thrusters": [5, 5, 0, 0]}, {"t": 4, "thrusters": [5, -5, 2, 2]}]},
])
def test_a_chunk_in_the_batch_kernel_equals_its_samples_one_by_one(scenario):
    """Per-vehicle parameters in one kernel: the rows equal run_sample's bit for bit, a
    sample whose draw is no vehicle (negative damping) keeps its row and its error."""
    from marine_sim.campaign.batched import run_chunk

    spec = spec_of(samples=6, seed=0, integration_step=0.004, trajectories=2,
                   initial={"u": 0.4}, scenario=dict(scenario, mode="thrust"),
                   parameters={"damping.linear[5]": {"dist": "normal", "std": 2.0},
                               "thrusters[0].limits.speed": {"dist": "uniform", "low": 15,
                                                             "high": 25}})
    rows = run_chunk(spec, range(6))
    single = [run_sample(spec, i) for i in range(6)]
    assert nan_safe(rows) == nan_safe(single)
    assert any(r["error"] for r in rows) and any(not r["error"] for r in rows)
    assert len(rows[0]["track_t"]) == len(single[0]["track_t"]) > 0 == len(rows[2]["track_t"])


EXAMPLES = sorted((Path(__file__).resolve().parents[2] / "examples" / "sweep").glob("*.yaml"))


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_every_example_spec_validates_and_its_first_sample_runs(path, tmp_path):
    from marine_sim.campaign.spec import load_spec

    raw = yaml.safe_load(path.read_text())
    if "identified" in raw:     # the worked example reads identify's output: give it one
        (tmp_path / "out" / "identify").mkdir(parents=True)
        (tmp_path / "out" / "identify" / "surge.json").write_text(json.dumps(
            {"mass_eff": 35.2, "mass_eff_std": 0.04, "linear_damping": 16.5,
             "linear_damping_std": 0.09}))
        (tmp_path / "examples" / "sweep").mkdir(parents=True)
        path = tmp_path / "examples" / "sweep" / path.name
        path.write_text(yaml.safe_dump(raw))
    spec = load_spec(path)
    from marine_sim.campaign.autopilot_spec import is_autopilot

    if is_autopilot(spec):      # its sample flies a real SITL: test/sitl/test_campaign_ardusub_sitl.py
        return
    row = run_sample(spec, 0)
    assert row["error"] == "" and all(math.isfinite(row[m]) for m in load_spec(path).metrics
                                      if not m.startswith("imo_"))


# ------------------------------------------------------------------------------ closed loops
CLOSED = {
    "zigzag": {"type": "zigzag", "duration": 40.0, "approach_time": 2.0, "rudder_deg": 20.0,
               "heading_deg": 20.0, "approach": {"wrench": [8.0, 0, 0, 0, 0, 0]},
               "steer": {"wrench": [0, 0, 0, 0, 0, 1.0]}, "length": 0.5},
    "depth_step": {"type": "depth_step", "duration": 20.0, "step": 1.0, "step_time": 2.0,
                   "kp": 60.0, "ki": 2.0, "kd": 40.0, "heave": {"wrench": [0, 0, 1, 0, 0, 0]}},
    "station_keeping": {"type": "station_keeping", "duration": 20.0, "kp": 20.0, "ki": 1.0,
                        "kd": 30.0, "kp_yaw": 5.0, "kd_yaw": 3.0, "kp_depth": 40.0,
                        "kd_depth": 30.0, "approach": {"wrench": [0, 0, 0, 0, 0, 0.5]}},
}
TOL = 1e-9       # relative: the stated tolerance between the batch and one sample at a time


def reference_metrics(spec, index) -> dict:
    """The stated controllers one sample at a time in plain scalar Python (math, not numpy),
    on a Simulator: an independent statement of each control law."""
    from marine_sim.campaign.closed_loop import zigzag_metrics
    from marine_sim.campaign.sample import start
    from marine_sim.campaign.scenarios import Trajectory
    from marine_sim.core.kinematics import quaternion_to_euler

    sc, dt = spec.scenario, spec.dt
    _, sim = start(spec, index)
    n = int(round(sc["duration"] / dt))
    t = np.round(np.arange(n + 1) * dt, 9)
    eta, nu = np.empty((n + 1, 6)), np.empty((n + 1, 6))

    def record(i):
        x = sim.state_vector
        eta[i, :3], eta[i, 3:], nu[i] = x[0:3], quaternion_to_euler(x[3:7]), x[7:13]

    record(0)
    a = np.asarray(sc["approach"])
    sign, heading, psi0, switches, integral, prev = 1.0, eta[0, 5], None, [], 0.0, None
    target, z0, psi_ref, i_ne = eta[0, :2].copy(), eta[0, 2], eta[0, 5], [0.0, 0.0]
    for i in range(1, n + 1):
        e, v = eta[i - 1], nu[i - 1]
        if sc["type"] == "zigzag":
            if i > 1:
                heading += math.remainder(eta[i - 1, 5] - eta[i - 2, 5], 2 * math.pi)
            u = a
            if t[i - 1] >= sc["approach_time"] - 1e-9:
                psi0 = heading if psi0 is None else psi0
                if sign * (heading - psi0) >= math.radians(sc["heading_deg"]):
                    sign = -sign
                    switches.append(float(t[i - 1]))
                u = a + sign * math.radians(sc["rudder_deg"]) * np.asarray(sc["steer"])
        elif sc["type"] == "depth_step":
            err = (z0 + sc["step"] if t[i - 1] >= sc["step_time"] - 1e-9 else z0) - e[2]
            integral += err * dt
            deriv = 0.0 if prev is None else (err - prev) / dt
            prev = err
            u = a + (sc["kp"] * err + sc["ki"] * integral + sc["kd"] * deriv) * \
                np.asarray(sc["heave"])
        else:
            en, ee = target[0] - e[0], target[1] - e[1]
            c, s = math.cos(e[5]), math.sin(e[5])
            i_ne = [i_ne[0] + en * dt, i_ne[1] + ee * dt]
            fx = sc["kp"] * (c * en + s * ee) + sc["ki"] * (c * i_ne[0] + s * i_ne[1]) \
                - sc["kd"] * v[0]
            fy = sc["kp"] * (-s * en + c * ee) + sc["ki"] * (-s * i_ne[0] + c * i_ne[1]) \
                - sc["kd"] * v[1]
            mz = sc["kp_yaw"] * math.remainder(psi_ref - e[5], 2 * math.pi) - \
                sc["kd_yaw"] * v[5]
            fz = sc["kp_depth"] * (z0 - e[2]) - sc["kd_depth"] * v[2]
            u = a + fx * np.asarray(sc["surge"]) + fy * np.asarray(sc["sway"]) + \
                mz * np.asarray(sc["yaw"]) + fz * np.asarray(sc["heave"])
        sim.set_body_wrench(u[:6])
        sim.advance(dt)
        record(i)
    traj = Trajectory(t, eta, nu)
    if sc["type"] == "zigzag":
        return zigzag_metrics(sc, traj, switches)
    if sc["type"] == "depth_step":
        return manoeuvres.step_response(t, eta[:, 2], sc["step_time"], z0, z0 + sc["step"],
                                        sc["band"])
    return manoeuvres.station_error(t, eta[:, 0], eta[:, 1], target, sc["settle_time"],
                                    sc["radius"])


def close(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return (math.isnan(a) and math.isnan(b)) or a == pytest.approx(b, rel=TOL, abs=1e-12)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(close(x, y) for x, y in zip(a, b))
    return a == b


@pytest.mark.parametrize("kind", sorted(CLOSED))
def test_a_closed_loop_chunk_in_the_batch_kernel_equals_the_stated_controller(kind):
    """The controllers vectorised across a chunk: the rows equal one sample at a time
    (run_sample) and the metrics equal the control law stated in scalar Python, within TOL."""
    from marine_sim.campaign.batched import run_chunk

    spec = spec_of(samples=4, seed=2, integration_step=0.005, trajectories=1,
                   initial={"u": 0.5}, scenario=CLOSED[kind],
                   parameters={"damping.linear[5]": {"dist": "normal", "std": 0.3},
                               "damping.linear[2]": {"dist": "normal", "std": 3.0}})
    rows = run_chunk(spec, range(4))
    single = [run_sample(spec, i) for i in range(4)]
    assert [sorted(r) for r in rows] == [sorted(r) for r in single]
    for r, s in zip(rows, single):
        assert r["error"] == "" and all(close(r[k], s[k]) for k in r), (r, s)
    for i in (0, 3):
        ref = reference_metrics(spec, i)
        assert all(close(rows[i][m], ref[m]) for m in spec.metrics if m in ref), (rows[i], ref)
    finite = [m for m in spec.metrics if all(math.isfinite(r[m]) for r in rows)]
    assert len(finite) >= 3, finite          # the manoeuvre happened: metrics were measured


def test_summary_streamed_from_the_folder_equals_the_whole_table_computed_at_once(tmp_path):
    """n, mean, std, quantiles and SRC/R^2 from running moments over a folder of several parts
    equal numpy on the whole table (lstsq on standardised variables); a large mean does not
    cancel."""
    pytest.importorskip("pyarrow")
    from marine_sim.campaign import results

    spec = spec_of(samples=60, seed=3, integration_step=0.02, metrics=["final_u", "final_x"],
                   parameters={"damping.linear[0]": {"dist": "normal", "std": 1.0},
                               "rigid_body.mass": {"dist": "uniform", "low": 29, "high": 31}},
                   environment={"water_density": {"dist": "normal", "mean": 1025.0,
                                                  "std": 1e-3}})
    rows = [run_sample(spec, i) for i in range(60)]
    out = tmp_path / "r.parquet"
    writer = results.ResultsWriter(out, spec, fresh=True, flush_rows=7)
    for k in range(0, 60, 5):
        writer.add(rows[k:k + 5])
    writer.flush()
    assert len(results.parts(out)) == 6     # a part each time >= 7 rows wait: 10, 20, ..
    names = ["damping.linear[0]", "rigid_body.mass", "env.water_density"]
    x = np.array([[r[p] for p in names] for r in rows])
    for source in (rows, out):
        s = results.summary(spec, source)
        assert s[""]["rows"] == 60 and s[""]["failed"] == 0
        for m in spec.metrics:
            y = np.array([r[m] for r in rows])
            assert s[m]["n"] == 60
            assert s[m]["mean"] == pytest.approx(y.mean(), rel=1e-12)
            assert s[m]["std"] == pytest.approx(y.std(ddof=1), rel=1e-9)
            assert s[m]["q05"] == pytest.approx(np.quantile(y, 0.05), rel=1e-12)
            xs = (x - x.mean(0)) / x.std(0)
            ys = (y - y.mean()) / y.std()
            a = np.column_stack([np.ones(60), xs])
            coef, *_ = np.linalg.lstsq(a, ys, rcond=None)
            resid = ys - a @ coef
            assert [s[m]["src"][p] for p in names] == pytest.approx(coef[1:], abs=1e-6)
            assert s[m]["r2"] == pytest.approx(1 - resid @ resid / (ys @ ys), abs=1e-9)
    text = results.summary_text(spec, out)
    assert text.startswith("60 samples (0 failed) of command_script on uris, seed 3, control "
                           "step dt 0.1 s, RK4 step 0.02 s")
    header = text.splitlines()[1]
    assert all(len(ln) == len(header) for ln in text.splitlines()[2:4])   # columns aligned


def test_the_tracks_plot_marks_the_turning_circle_metrics_of_each_row(tmp_path):
    """The marks on tracks.png sit where the row's advance, transfer and tactical diameter
    say (measured from the execute point along and across the approach heading)."""
    pytest.importorskip("pyarrow")
    pytest.importorskip("matplotlib")
    from marine_sim.campaign import results

    spec = spec_of(samples=3, integration_step=0.005, trajectories=2, initial={"u": 0.5,
                   "yaw": 0.7}, scenario={
                       "type": "turning_circle", "duration": 30.0, "approach_time": 2.0,
                       "approach": {"wrench": [8.0, 0, 0, 0, 0, 0]},
                       "steer": {"wrench": [0, 0, 0, 0, 0, 1.0]}, "steady_window": 5.0})
    rows = [run_sample(spec, i) for i in range(3)]
    results.write_rows(tmp_path / "r", spec, rows)
    names = [p.name for p in results.plot(spec, tmp_path / "r", tmp_path / "plots")]
    assert names == ["histograms.png", "tracks.png"]
    for r in rows[:2]:
        m = results.track_marks(spec.scenario, r)
        (e0, n0), (e9, n9), (ea, na) = m["execute"], m["90"], m["advance"]
        assert math.hypot(ea - e0, na - n0) == pytest.approx(r["advance"], rel=1e-9)
        assert math.hypot(e9 - ea, n9 - na) == pytest.approx(r["transfer"], rel=1e-9)
        assert abs(m["across180"]) == pytest.approx(r["tactical_diameter"], rel=1e-9)
        heading = math.atan2(ea - e0, na - n0)            # the approach line: yaw 0.7 rad
        assert heading == pytest.approx(0.7, abs=0.02)


def test_a_single_results_file_becomes_the_first_part_of_a_resumed_folder(tmp_path):
    pytest.importorskip("pyarrow")
    import pyarrow.parquet as pq

    from marine_sim.campaign import results

    spec = spec_of(samples=4)
    rows = [run_sample(spec, i) for i in range(4)]
    out = tmp_path / "r.parquet"
    pq.write_table(results.to_table(spec, rows[:2]), out)       # one file, not a folder
    assert results.done_samples(out, spec).tolist() == [True, True, False, False]
    writer = results.ResultsWriter(out, spec, fresh=False)
    writer.add(rows[2:])
    writer.flush()
    assert out.is_dir() and [p.name for p in results.parts(out)] == [
        "part-000000.parquet", "part-000001.parquet"]
    assert nan_safe(results.read_rows(out, spec)) == nan_safe(rows)
    with pytest.raises(Exception, match="another campaign"):
        results.done_samples(out, spec_of(samples=4, seed=9))
