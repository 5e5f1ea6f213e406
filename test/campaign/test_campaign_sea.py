"""Campaigns drawing the sea state and the wind: the draws reach the sample's environment, the
waves' phases follow the sample's seed, and such samples run one by one (the batch kernel
evaluates no waves or wind)."""
import pytest

from marine_sim.campaign.batched import draws_sea, run_chunk
from marine_sim.campaign.sample import build, draw, run_sample, sample_seed
from marine_sim.campaign.spec import SpecError, parse_spec


def otter_spec(**env):
    return parse_spec({"vehicle": "otter", "samples": 3, "seed": 5, "dt": 0.1,
                       "environment": env,
                       "scenario": {"type": "command_script", "duration": 1.0,
                                    "steps": [{"t": 0, "wrench": [20, 0, 0, 0, 0, 0]}]}},
                      "spec.yaml")


def test_sea_draws_reach_the_environment():
    spec = otter_spec(waves={"hs": {"dist": "uniform", "low": 0.5, "high": 2.0}, "tp": 5.0},
                      wind={"speed": {"dist": "list", "values": [4.0, 8.0]}})
    assert draws_sea(spec)
    for i in range(3):
        values = draw(spec, i)
        _, env, _ = build(spec, values, sample_seed(spec.seed, i))
        assert 0.5 <= env.waves.hs <= 2.0 and env.waves.hs == values["env.waves.hs"]
        assert env.waves.tp == 5.0 and env.wind.speed in (4.0, 8.0)
        assert env.waves.seed == sample_seed(spec.seed, i) % 2 ** 32
    rows = run_chunk(spec, range(3))
    assert rows == [run_sample(spec, i) for i in range(3)]
    assert not any(r["error"] for r in rows)


def test_sea_draw_errors_name_the_key():
    with pytest.raises(SpecError, match=r"environment\.waves\.tp"):
        otter_spec(waves={"hs": 1.0})
    with pytest.raises(SpecError, match=r"environment\.wind\.gust"):
        otter_spec(wind={"speed": 1.0, "gust": 2})
