# The Python module against the C++ environment: shapes, dtypes, bit-for-bit agreement with
# `tdctm rollout --json` and `tdctm inspect --json`, VecEnv auto-reset, bad input.
import json
import math
import subprocess

import numpy as np
import pytest

import tdctm
from conftest import TDCTM_BIN


def cli(*args):
    out = subprocess.run([TDCTM_BIN, *args], check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def test_reset_and_step_shapes_and_dtypes():
    env = tdctm.Env()  # the paper's scenario, as the CLI's default
    K = env.gt_count
    assert K == 25
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.float32 and obs.shape == (2 * K + 4,)
    assert env.observation_space["shape"] == (2 * K + 4,)
    assert env.observation_space["dtype"] == "float32"
    assert env.action_space["shape"] == (3,)
    assert env.action_space["high"][0] == 20.0
    assert np.all(env.observation_space["low"] <= obs) and np.all(obs <= env.observation_space["high"])
    assert set(info) >= {"position", "served", "step", "realization", "mission_time_s", "hover_s", "woken", "success"}
    assert info["served"].dtype == np.bool_ and info["served"].shape == (K,)
    obs2, reward, terminated, truncated, info2 = env.step(np.array([20.0, math.pi / 2, 0.3]))
    assert obs2.dtype == np.float32 and obs2.shape == obs.shape
    assert isinstance(reward, float) and terminated is False and truncated is False
    assert info2["step"] == 1 and info2["position"].shape == (3,)


@pytest.mark.parametrize("fading", ["rician", "los_only"])
def test_bit_for_bit_with_the_cli_rollout(tmp_path, fading):
    rng = np.random.default_rng(5)
    actions = np.column_stack([rng.uniform(0, 20, 40), rng.uniform(0, math.pi, 40), rng.uniform(0, 2 * math.pi, 40)])
    path = tmp_path / "actions.csv"
    path.write_text("".join(f"{a[0]!r},{a[1]!r},{a[2]!r}\n" for a in actions))
    want = cli("rollout", "--K", "10", "--fading", fading, "--actions", str(path), "--realization", "2", "--json")
    env = tdctm.Env(overrides={"gts.count": 10}, fading=fading)
    _, info = env.reset(seed=2)
    assert list(info["position"]) == want["start"]
    for a, s in zip(actions, want["steps"]):
        _, reward, terminated, truncated, info = env.step(a)
        assert list(info["position"]) == s["position"]
        assert reward == s["reward"] and info["hover_s"] == s["hover_s"] and info["woken"] == s["woken"]
        assert (terminated or truncated) == s["done"]
    assert info["mission_time_s"] == want["metrics"]["mission_time_s"]
    assert info["energy_j"] == want["metrics"]["energy_j"]


def test_city_and_inspect_match_the_cli():
    env = tdctm.Env(preset="high-rise", overrides={"gts.count": 8})
    c = env.city()
    want = cli("city", "--preset", "high-rise", "--K", "8", "--json")
    assert c["buildings"].shape == (len(want["buildings"]), 5)
    assert c["gts"].tolist() == want["gts"]
    assert c["buildings"].tolist() == want["buildings"]
    assert c["scenario_hash"] == want["scenario_hash"] == env.scenario_hash
    got = env.inspect([500.0, 400.0, 100.0])
    ins = cli("inspect", "--preset", "high-rise", "--K", "8", "--uav", "500,400,100", "--json")
    assert len(got) == 8
    for g, w in zip(got, ins["gts"]):
        assert g == w


def test_vecenv_equals_single_envs_and_auto_resets():
    over = {"gts.count": 6, "mission.max_steps": 5}
    n = 4
    venv = tdctm.VecEnv(n, overrides=over)
    obs, info = venv.reset(seed=10)
    assert obs.shape == (n, 2 * 6 + 4) and obs.dtype == np.float32
    assert info["realization"].tolist() == [10, 11, 12, 13]
    singles = [tdctm.Env(overrides=over) for _ in range(n)]
    for i, e in enumerate(singles):
        o, _ = e.reset(seed=10 + i)
        assert np.array_equal(o, obs[i])
    rng = np.random.default_rng(1)
    for t in range(5):
        acts = np.column_stack([rng.uniform(0, 20, n), rng.uniform(0, math.pi, n), rng.uniform(0, 2 * math.pi, n)])
        obs, rew, term, trunc, info = venv.step(acts)
        for i, e in enumerate(singles):
            o, r, te, tr, _ = e.step(acts[i])
            assert r == rew[i] and te == term[i] and tr == trunc[i]
            if te or tr:
                assert np.array_equal(o, info["final_observation"][i])
                assert info["final_realization"][i] == 10 + i
            else:
                assert np.array_equal(o, obs[i])
                assert np.all(np.isnan(info["final_observation"][i]))
    # Every episode ended by step 5 (N_max = 5) and was reset to the next realizations, in order.
    assert np.all(term | trunc)
    assert info["realization"].tolist() == [14, 15, 16, 17]
    assert info["step"].tolist() == [0, 0, 0, 0]


def test_bad_input_raises_value_error_naming_it():
    env = tdctm.Env(overrides={"gts.count": 5})
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        env.step(np.zeros(2))
    with pytest.raises(ValueError):
        env.step(np.array([float("nan"), 0.0, 0.0]))
    with pytest.raises(ValueError, match="gts.cuont"):
        tdctm.Env(overrides={"gts.cuont": 5})
    with pytest.raises(ValueError, match="gts.count"):
        tdctm.Env(overrides={"gts.count": -3})
    with pytest.raises(ValueError, match="start"):
        env.reset(options={"start": [1.0, 2.0]})
    with pytest.raises(ValueError, match=r"\(4, 3\)"):
        tdctm.VecEnv(4).step(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="not finite"):
        v = tdctm.VecEnv(2)
        v.reset()
        v.step(np.array([[0.0, 0.0, 0.0], [float("inf"), 0.0, 0.0]]))
    short = tdctm.Env(overrides={"gts.count": 5, "mission.max_steps": 1})
    short.reset()
    short.step([0.0, 0.0, 0.0])
    with pytest.raises(RuntimeError, match="reset"):
        short.step([0.0, 0.0, 0.0])
