# tdctm.compare from Python: the harness's runs as dicts, Python policies in the same tables,
# errors inside a policy fail only that run, the CLI's files with out=, Ctrl-C.
import csv
import math
import os
import signal
import threading
import time

import numpy as np
import pytest

import tdctm

RUNS_COLUMNS = ["scenario", "scenario_hash", "K", "solver", "realization", "start_x", "start_y", "start_z",
                "fading_seed", "status", "error", "success", "mission_time_s", "steps", "flight_distance_m",
                "hover_time_s", "served", "gts", "violations", "energy_j", "lower_bound_s", "ratio_to_bound", "prepare_s",
                "plan_s", "act_s", "decision_us", "rank", "belief", "belief_hash", "train_seed"]


def nearest_first(gts):
    """Fly level at full speed toward the nearest unserved GT (a policy written in Python)."""
    def fn(obs, info):
        p = info["position"]
        left = [g for g, s in zip(gts, info["served"]) if not s]
        g = min(left, key=lambda g: math.hypot(g[0] - p[0], g[1] - p[1]))
        return np.array([20.0, math.pi / 2, math.atan2(g[1] - p[1], g[0] - p[0]) % (2 * math.pi)])
    return fn


def test_compare_runs_builtins_and_a_python_policy(tmp_path):
    gts = tdctm.Env(overrides={"gts.count": 6}).city()["gts"]
    rows = tdctm.compare(solvers=["greedy", "scan"], K=[6], realizations=4, fading="los_only",
                         policies={"mine": nearest_first(gts)}, out=str(tmp_path / "out"), jobs=2)
    assert len(rows) == 3 * 4
    assert list(rows[0].keys()) == RUNS_COLUMNS
    mine = [r for r in rows if r["solver"] == "mine"]
    assert len(mine) == 4 and all(r["status"] == "ok" for r in mine)
    assert sum(r["success"] for r in mine) >= 3
    for r in rows:
        if r["success"]:
            assert r["mission_time_s"] >= r["lower_bound_s"]
    # The same realizations for every solver.
    starts = {(r["realization"], r["start_x"]) for r in rows}
    assert len(starts) == 4
    with open(tmp_path / "out" / "runs.csv") as f:
        file_rows = list(csv.DictReader(f))
    assert len(file_rows) == len(rows) and list(file_rows[0].keys()) == RUNS_COLUMNS
    assert [r["solver"] for r in file_rows] == [r["solver"] for r in rows]
    assert os.path.exists(tmp_path / "out" / "summary.md")


def test_a_policy_that_raises_fails_only_its_run():
    def fn(obs, info):
        if info["realization"] == 1:
            raise ValueError("boom in realization 1")
        return [0.0, 0.0, 0.0]
    rows = tdctm.compare(policies={"thrower": fn}, K=[4], realizations=3, jobs=1)
    by = {r["realization"]: r for r in rows}
    assert by[1]["status"] == "failed" and "boom in realization 1" in by[1]["error"]
    assert by[0]["status"] == "ok" and by[2]["status"] == "ok"


def test_bad_arguments_raise_value_error():
    with pytest.raises(ValueError, match="nosuch"):
        tdctm.compare(solvers=["nosuch"], K=[4], realizations=1)
    with pytest.raises(ValueError, match="built-in"):
        tdctm.compare(policies={"greedy": lambda o, i: [0, 0, 0]}, K=[4], realizations=1)
    with pytest.raises(ValueError, match="not callable"):
        tdctm.compare(policies={"x": 3}, K=[4], realizations=1)
    with pytest.raises(ValueError, match="gts.count"):
        tdctm.compare(solvers=["greedy"], K=[-1], realizations=1)
    rows = tdctm.compare(policies={"bad_action": lambda o, i: [1.0, 2.0]}, K=[4], realizations=1)
    assert rows[0]["status"] == "failed" and "3 numbers" in rows[0]["error"]
    # A policy of an earlier call, named again without passing it: its runs fail, clearly.
    rows = tdctm.compare(solvers=["bad_action"], K=[4], realizations=1)
    assert rows[0]["status"] == "failed" and "not given" in rows[0]["error"]
    with pytest.raises(ValueError, match="seed"):
        tdctm.Env().reset(seed=-1)


def test_ctrl_c_stops_the_comparison():
    def slow(obs, info):
        time.sleep(0.002)
        return [0.0, 0.0, 0.0]
    threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
    t0 = time.time()
    with pytest.raises(KeyboardInterrupt):
        tdctm.compare(policies={"slow": slow}, K=[4], realizations=200, jobs=1)
    assert time.time() - t0 < 10  # 200 runs of 200 slow steps would take 80 s
    # Python's own handler is back.
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
