"""wallfollow.Simulation: stepping, ground truth, and Python controllers (the
Rust Braitenberg re-implemented in Python gives the Rust trajectory, bit for bit)."""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

import wallfollow
from conftest import DATA, REPO

sys.path.insert(0, str(REPO / "python" / "examples"))
from braitenberg import Braitenberg  # noqa: E402

FIG5 = "scenarios/paper-fig5.toml"
BOX = DATA / "braitenberg.toml"


def poses(sim, steps):
    out = []
    for _ in range(steps):
        sim.step()
        out.append([sim.pose(n) for n in sim.robots])
    return out


def test_a_simulation_steps_the_world_of_run():
    sim = wallfollow.Simulation(FIG5, overrides={"experiment.duration_s": 8})
    assert (sim.steps, sim.time_s, sim.robots) == (0, 0.0, ["leader", "follower"])
    assert sim.pose("leader") == (0.30, 0.075, 0.0)
    sim.step(250)
    assert sim.steps == 250 and math.isclose(sim.time_s, 250 * 0.032)
    # the same world as wallfollow.run's: its final poses after the same steps
    r = wallfollow.run(FIG5, overrides={"experiment.duration_s": 8}, logs=False)
    assert r.steps == 250
    assert [sim.pose(n) for n in sim.robots] == [tuple(p) for p in r._output.final_poses]
    st = sim.states
    assert list(st["robot"]) == ["leader", "follower"]
    for k in ["x", "y", "theta", "left_rad_s", "right_rad_s", "clearance_m"]:
        assert st[k].dtype == np.float64 and st[k].shape == (2,)
    assert (st["x"][1], st["y"][1], st["theta"][1]) == sim.pose("follower")
    assert st["mode"][0] in ("wall_follow", "wall_lost") and st["mode"][1] in ("tracking", "avoiding", "target_lost")
    assert list(st["contacts"]) == [0, 0] and st["touching"].dtype == bool
    with pytest.raises(KeyError, match='unknown robot "nobody" \\(robots are: leader, follower\\)'):
        sim.pose("nobody")


def test_readings_and_ground_truth_match_the_logs(tmp_path):
    sim = wallfollow.Simulation(FIG5)
    before = sim.readings("follower")
    assert (before.ir_raw, before.rab, before.self_id, before.dt_s) == ((0,) * 8, [], 1, 0.032)
    sim.step(200)
    r = sim.readings("follower")
    det = sim.ground_truth_detections("follower")
    assert len(r.ir_raw) == 8 and all(isinstance(v, int) and 0 <= v <= 4095 for v in r.ir_raw)
    assert len(det) == len(r.rab) > 0
    for k, (m, d) in enumerate(zip(r.rab, det)):
        assert d["index"] == k
        assert (m.bearing_rad, m.range_m) == (d["bearing_rad"], d["range_m"])  # ideal wire
        assert d["sender"] == sim.robots[m.sender]
        assert d["provenance"] in ("direct", "wall", "corner", "body")
        assert (d["surface"] == "") == (d["provenance"] == "direct")
    # the detections.csv rows of that step are the same
    full = wallfollow.run(FIG5, overrides={"experiment.duration_s": 200 * 0.032})
    df = full.detections
    rows = df[(df["robot"] == "follower") & (df["t"] == round(200 * 0.032, 3))]
    assert list(rows["provenance"]) == [d["provenance"] for d in det]
    assert list(rows["steered"]) == [int(d["steered"]) for d in det]
    assert np.allclose(rows["true_bearing_rad"], [d["true_bearing_rad"] for d in det], atol=5e-7)
    ir_max = full.trajectory.query("robot == 'follower'")["ir_max"].iloc[-1]
    assert ir_max == max(r.ir_raw) == sim.states["ir_max"][1]


def test_a_python_braitenberg_drives_exactly_as_the_rust_one():
    rust = wallfollow.Simulation(BOX)
    python = wallfollow.Simulation(BOX)
    a, b = Braitenberg(), Braitenberg()
    python.set_controller("a", a)
    python.set_controller("b", b.step)  # a bound method: any callable will do
    ours, theirs = poses(python, 600), poses(rust, 600)
    assert a.calls == b.calls == 600
    assert ours == theirs  # bit for bit
    assert list(python.states["mode"]) == ["python", "python"]
    assert list(rust.states["mode"]) == ["braitenberg", "braitenberg"]
    # the robots really moved and turned away from walls
    assert math.dist(theirs[0][0][:2], theirs[-1][0][:2]) > 0.05
    assert max(max(python.readings(n).ir_raw) for n in python.robots) >= 0


def test_python_controllers_are_deterministic_and_can_be_removed():
    def run(seed):
        sim = wallfollow.Simulation(FIG5, seed=seed)
        state = {"turn": 0.0}

        def wobble(readings):
            # reacts to what it senses: IR and the R&B readings
            state["turn"] = 0.9 * state["turn"] + 0.1 * sum(m.bearing_rad for m in readings.rab)
            near = max(readings.ir_raw) > 300
            return (2.0 - state["turn"] - (3.0 if near else 0.0), 2.0 + state["turn"])

        sim.set_controller("follower", wobble)
        trace = poses(sim, 300)
        sim.set_controller("follower", None)  # the scenario's tracker again
        trace += poses(sim, 50)
        return trace, sim.states["mode"][1]

    first, mode = run(3)
    assert first == run(3)[0]
    assert first != run(4)[0]
    assert mode in ("tracking", "avoiding", "target_lost")


def test_controller_errors_are_raised_from_step():
    sim = wallfollow.Simulation(FIG5)
    calls = []

    def fails(readings):
        calls.append(readings.self_id)
        if len(calls) == 5:
            raise ZeroDivisionError("boom")
        return (1.0, 1.0)

    sim.set_controller("follower", fails)
    with pytest.raises(ZeroDivisionError, match="boom"):
        sim.step(100)
    assert sim.steps == 5 and calls == [1] * 5
    sim.set_controller("follower", lambda r: "fast")
    with pytest.raises(TypeError, match=r'robot "follower": a controller must return \(left_rad_s, right_rad_s\)'):
        sim.step()
    with pytest.raises(TypeError, match="callable"):
        sim.set_controller("follower", 42)
    with pytest.raises(KeyError):
        sim.set_controller("nobody", lambda r: (0.0, 0.0))


def test_invalid_scenarios_raise_as_in_load():
    with pytest.raises(wallfollow.ScenarioError) as e:
        wallfollow.Simulation(FIG5, overrides=["robots.follower.track.target=leadr"])
    with pytest.raises(wallfollow.ScenarioError) as f:
        wallfollow.load(FIG5, overrides=["robots.follower.track.target=leadr"])
    assert str(e.value) == str(f.value)
    with pytest.raises(TypeError, match="wallfollow.Scenario or the path"):
        wallfollow.Simulation(3.5)
