"""Identification I/O: the MCAP reader (against a recording written here with the simulator
node's topics and types), the CLI's JSON keys, and --write-vehicle."""
from __future__ import annotations

import json

import numpy as np
import pytest

from marine_sim.identification import IdentificationError, identify, make_experiment
from marine_sim.identification.data import write_csv
from marine_sim.identification.logs import load_mcap

pytest.importorskip("mcap_ros2")


def _exact(n=3001, dt=0.01, m=35.2112, dl=16.5387):
    t = np.arange(n) * dt
    tau = 20.0 * np.sin(2 * np.pi * t / 6.0) + np.where((t % 8) < 4, 10.0, -10.0)
    nu = np.zeros(n)
    for k in range(n - 1):          # exact for tau held over the sample
        a = np.exp(-dl / m * dt)
        nu[k + 1] = nu[k] * a + tau[k] / dl * (1 - a)
    return t, tau, nu


def _write_mcap(path, t, thrusts, names, nu_frd, yaw=0.3):
    from mcap_ros2.writer import Writer

    from marine_sim.frames import frame_set
    from marine_sim.ros.recorder import message_definition
    from marine_sim.core.kinematics import euler_to_quaternion

    fs = frame_set("enu")
    q = fs.quat_out(euler_to_quaternion(0.0, 0.0, yaw))
    with open(path, "wb") as fh:
        w = Writer(fh)
        so = w.register_msgdef("nav_msgs/msg/Odometry", message_definition("nav_msgs/msg/Odometry"))
        sj = w.register_msgdef("sensor_msgs/msg/JointState",
                               message_definition("sensor_msgs/msg/JointState"))
        x = 0.0
        for k, tk in enumerate(t):
            ns = int(round(tk * 1e9))
            stamp = {"sec": ns // 10**9, "nanosec": ns % 10**9}
            lin = fs.body_vec_out([nu_frd[k], 0.0, 0.0])
            p = fs.world_vec_out([x * np.cos(yaw), x * np.sin(yaw), 0.0])
            w.write_message("/odom", so, {
                "header": {"stamp": stamp, "frame_id": fs.world}, "child_frame_id": fs.body,
                "pose": {"pose": {"position": {"x": p[0], "y": p[1], "z": p[2]},
                                  "orientation": {"w": q[0], "x": q[1], "y": q[2], "z": q[3]}},
                         "covariance": [0.0] * 36},
                "twist": {"twist": {"linear": {"x": lin[0], "y": lin[1], "z": lin[2]},
                                    "angular": {"x": 0.0, "y": 0.0, "z": 0.0}},
                          "covariance": [0.0] * 36}}, log_time=ns, publish_time=ns)
            w.write_message("/thrusters/state", sj, {
                "header": {"stamp": stamp, "frame_id": ""}, "name": list(names),
                "position": [], "velocity": [], "effort": list(thrusts[k])},
                log_time=ns, publish_time=ns)
            if k + 1 < len(t):
                x += 0.5 * (nu_frd[k] + nu_frd[k + 1]) * (t[k + 1] - t[k])
        w.finish()


def test_mcap_reader_converts_frames_and_thrusts(tmp_path):
    # the recorder embeds the ROS 2 message definitions, which come with the ROS message packages
    pytest.importorskip("nav_msgs.msg", reason="ROS 2 message packages not installed")
    t, tau, nu = _exact()
    # two surge thrusters (port, starboard), listed in the message in the other order
    B = np.zeros((6, 2))
    B[0] = 1.0
    B[5] = [-0.2, 0.2]
    thr = np.column_stack([0.5 * tau, 0.5 * tau])
    path = tmp_path / "run.mcap"
    _write_mcap(path, t, thr[:, ::-1], ["stbd", "port"], nu)
    exp = load_mcap(path, "surge", configuration_matrix=B, thruster_names=("port", "stbd"))
    assert np.allclose(exp.vel, nu, atol=1e-9)          # FLU -> FRD (and back) exact
    assert np.allclose(exp.tau, tau, atol=1e-9)
    assert np.allclose(exp.pos[-1], np.trapezoid(nu, t), atol=1e-6)   # along the body axis
    res = identify(exp, method="integral", tau_hold="zoh", terms=("linear",))
    assert res.physical["mass_eff"] == pytest.approx(35.2112, rel=1e-4)
    assert res.physical["linear_damping"] == pytest.approx(16.5387, rel=1e-4)
    with pytest.raises(IdentificationError, match="needs the vehicle"):
        load_mcap(path, "surge")


def test_cli_json_keys_and_write_vehicle(tmp_path, capsys):
    from marine_sim.cli.main import main
    from marine_sim.vehicle.file import load_vehicle

    t, tau, nu = _exact()
    rng = np.random.default_rng(0)
    log = tmp_path / "surge.csv"
    write_csv(log, make_experiment(t, tau, vel=nu + rng.normal(scale=0.003, size=t.size)))
    out = tmp_path / "uris_id.yaml"
    rc = main(["identify", str(log), "--dof", "surge", "--method", "both", "--json",
               "--tau-hold", "zoh", "--drop", "quadratic", "--vehicle", "uris",
               "--write-vehicle", str(out), "--plot", str(tmp_path / "fit.png")])
    assert rc == 0
    obj = json.loads(capsys.readouterr().out)
    keys = {"mass_eff", "mass_eff_std", "linear_damping", "linear_damping_std",
            "quadratic_damping", "quadratic_damping_std", "bias", "bias_std", "alpha", "beta",
            "gamma", "delta", "residual_std", "chi2", "dof_count", "method", "significant",
            "chi2_p", "chi2_verdict", "tau_hold", "tau_hold_choice", "covariance"}
    assert set(obj) == {"direct", "integral"}
    direct_keys = keys | {"sg_window", "sg_order"}   # the Savitzky-Golay choice, reported
    for method in ("direct", "integral"):
        assert set(obj[method]) == (direct_keys if method == "direct" else keys)
        assert obj[method]["method"] == method
        r = obj[method]
        assert abs(r["mass_eff"] - 35.2112) < 3 * r["mass_eff_std"]
        assert r["alpha"] == pytest.approx(-r["linear_damping"] / r["mass_eff"])
        cov = r["covariance"]        # what `marine-sim sweep` draws from: stds on its diagonal
        for i, name in enumerate(cov["names"]):
            assert cov["matrix"][i][i] == pytest.approx(r[f"{name}_std"] ** 2, rel=1e-9, abs=0)
    assert obj["direct"]["sg_window"] % 2 == 1 and obj["direct"]["sg_order"] == 3
    veh = load_vehicle(out)
    assert veh.hull.added_mass[0, 0] == pytest.approx(obj["integral"]["mass_eff"] - 30.0,
                                                       rel=1e-5)
    assert veh.hull.linear_damping[0, 0] == pytest.approx(obj["integral"]["linear_damping"],
                                                          rel=1e-5)
    text = out.read_text()
    assert "Checked against the identification means" in text        # comments kept
    assert (tmp_path / "fit.png").stat().st_size > 1000
    # the eta model adds eta, eta_std; a bad log gives exit code 2 and a message
    rc = main(["identify", str(log), "--dof", "surge", "--model", "eta", "--method",
               "integral", "--json", "--tau-hold", "zoh"])
    assert rc == 0 and {"eta", "eta_std"} <= set(json.loads(capsys.readouterr().out))
    bad = tmp_path / "bad.csv"
    bad.write_text("t,tau,vel\n0,1,0\n0.1,2,0.1\n0.1,3,0.2\n")
    assert main(["identify", str(bad), "--dof", "surge"]) == 2
    assert "only 3 samples" in capsys.readouterr().err
