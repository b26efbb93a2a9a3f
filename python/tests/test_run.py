"""wallfollow.load / run / sweep against the CLI: the same files byte for byte,
the same summary, the same error messages; the GIL released during long work."""

import _thread
import json
import threading
import time
from pathlib import Path

import pandas as pd
import pytest

import wallfollow
from conftest import DATA, cli

FIG5 = "scenarios/paper-fig5.toml"
SHORT = ["experiment.duration_s=15"]


def test_the_issue_target_command_prints_the_follower_contacts():
    contacts = wallfollow.run(FIG5).summary["robots"]["follower"]["contacts"]
    assert contacts == 0 and isinstance(contacts, int)


def test_run_out_writes_exactly_the_cli_files(tmp_path):
    ours, theirs = tmp_path / "py", tmp_path / "cli"
    r = wallfollow.run(FIG5, out=ours, overrides=SHORT, seed=4)
    p = cli("run", FIG5, "--out", str(theirs), "--seed", "4", "--set", SHORT[0])
    assert p.returncode == 0, p.stderr
    names = sorted(f.name for f in theirs.iterdir())
    assert names == [
        "detections.csv", "ir.csv", "summary.json", "trajectory.csv", "trajectory.png", "trajectory.svg", "world.json",
    ]
    assert sorted(f.name for f in ours.iterdir()) == names
    for name in names:
        assert (ours / name).read_bytes() == (theirs / name).read_bytes(), name
    assert r.summary == json.loads((theirs / "summary.json").read_text())
    assert r.summary_json == (theirs / "summary.json").read_text()
    assert r.out == ours
    # the logs read from the directory
    assert r.trajectory.equals(wallfollow.read_csv(theirs / "trajectory.csv"))


def test_run_in_memory_gives_the_cli_logs_and_summary(tmp_path):
    r = wallfollow.run(FIG5, overrides={"experiment.duration_s": 15, "robots.follower.track.mirror_filter": "gated"})
    p = cli(
        "run", FIG5, "--out", str(tmp_path), "--set", "experiment.duration_s=15",
        "--set", "robots.follower.track.mirror_filter=gated", "--no-plots",
    )
    assert p.returncode == 0, p.stderr
    assert r.out is None
    assert r.summary == json.loads((tmp_path / "summary.json").read_text())
    assert r._output.trajectory_csv == (tmp_path / "trajectory.csv").read_bytes()
    assert r._output.detections_csv == (tmp_path / "detections.csv").read_bytes()
    assert r._output.ir_csv == (tmp_path / "ir.csv").read_bytes()
    assert len(r.ir) == 2 * r.steps
    traj, det = r.trajectory, r.detections
    assert isinstance(traj, pd.DataFrame) and isinstance(det, pd.DataFrame)
    assert list(traj.columns)[:5] == ["t", "robot", "x", "y", "theta"]
    assert len(traj) == 2 * r.steps
    assert set(traj["robot"]) == {"leader", "follower"}
    assert set(det["provenance"]) <= {"direct", "wall", "corner", "body"}
    assert traj["steered_sender"].isin(["", "leader", "follower"]).all()
    assert traj.equals(pd.read_csv(tmp_path / "trajectory.csv", dtype={c: str for c in [
        "robot", "mode", "steered_sender", "steered_provenance"]}, keep_default_na=False))


def test_a_scenario_object_runs_and_takes_further_overrides():
    s = wallfollow.load(FIG5, overrides=["experiment.duration_s=5"], seed=2)
    assert (s.name, s.seed, s.duration_s, s.robots) == ("paper-fig5", 2, 5.0, ["leader", "follower"])
    assert dict(s.controllers) == {"leader": "wall_follow", "follower": "track"}
    assert s.steps == round(5 / s.dt_s)
    r = wallfollow.run(s, overrides={"robots.follower.track.distance_m": 0.12})
    assert r.scenario.overrides == ["experiment.duration_s=5", "robots.follower.track.distance_m=0.12"]
    assert r.summary["seed"] == 2 and r.summary["duration_s"] == 5.0
    again = wallfollow.run(s, logs=False)
    assert again.summary == wallfollow.run(FIG5, overrides=["experiment.duration_s=5"], seed=2).summary
    with pytest.raises(ValueError, match="logs=False"):
        again.trajectory


def test_plot_returns_a_matplotlib_figure(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    r = wallfollow.run(FIG5, overrides=SHORT, logs=False)
    fig = r.plot()
    assert isinstance(fig, matplotlib.figure.Figure)
    ax = fig.axes[0]
    assert ax.get_title() == "paper-fig5 (seed 7)"
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["leader", "follower"]
    fig.savefig(tmp_path / "fig5.png")
    assert (tmp_path / "fig5.png").stat().st_size > 10_000


def cli_error(*args):
    p = cli(*args)
    assert p.returncode == 2, (p.returncode, p.stderr)
    line = p.stderr.strip()
    assert line.startswith("error: ") and "\n" not in line
    return line[len("error: "):]


@pytest.mark.parametrize(
    "path, overrides",
    [
        (FIG5, ["robots.follwer.track.distance_m=0.1"]),
        (FIG5, ["robots.follower.track.target=leadr"]),
        (FIG5, ["experiment.duration_s=-3"]),
        (FIG5, ["no-equals-sign"]),
        ("scenarios/does-not-exist.toml", []),
        (str(DATA / "tiny-sweep.toml"), []),
    ],
)
def test_errors_raise_scenario_error_with_the_cli_message(path, overrides):
    expected = cli_error("validate", path, *[a for o in overrides for a in ("--set", o)])
    with pytest.raises(wallfollow.ScenarioError) as e:
        wallfollow.load(path, overrides=overrides)
    assert str(e.value) == expected
    with pytest.raises(wallfollow.ScenarioError) as e:
        wallfollow.run(path, overrides=overrides)
    assert str(e.value) == expected
    assert isinstance(e.value, wallfollow.WallfollowError)


def test_a_run_refused_for_its_size_has_the_cli_message(tmp_path):
    expected = cli_error("run", FIG5, "--out", str(tmp_path / "x"), "--max-output-bytes", "1000")
    with pytest.raises(wallfollow.ScenarioError) as e:
        wallfollow.run(FIG5, out=tmp_path / "x", max_output_bytes=1000)
    assert str(e.value) == expected
    assert not (tmp_path / "x").exists()


def test_a_failing_run_raises_run_error_with_the_cli_message(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    p = cli("run", FIG5, "--out", str(blocker / "out"), "--set", SHORT[0])
    assert p.returncode == 1
    with pytest.raises(wallfollow.RunError) as e:
        wallfollow.run(FIG5, out=blocker / "out", overrides=SHORT)
    assert "error: " + str(e.value) == p.stderr.strip()
    assert str(e.value).startswith("running scenarios/paper-fig5.toml: ")


def progress_while(work):
    """How often this thread counted while `work` ran in another thread, and for
    how long it ran, s."""
    done = threading.Event()
    t = threading.Thread(target=lambda: (work(), done.set()))
    start = time.perf_counter()
    t.start()
    count = 0
    while not done.is_set():
        count += 1
    elapsed = time.perf_counter() - start
    t.join()
    return count, elapsed


def test_the_gil_is_released_during_a_long_run():
    # long enough to watch (a tenth of a second or more) however fast the simulator
    count, elapsed = progress_while(lambda: wallfollow.run(FIG5, overrides=["experiment.duration_s=2400"], logs=False))
    assert elapsed > 0.1
    # a thread holding the GIL throughout would leave this one a handful of
    # switch intervals (5 ms each): it counted all along instead
    assert count > 100_000, (count, elapsed)


def test_the_gil_is_released_while_a_simulation_steps():
    sim = wallfollow.Simulation(FIG5)
    count, elapsed = progress_while(lambda: sim.step(80_000))
    assert sim.steps == 80_000 and elapsed > 0.1
    assert count > 100_000, (count, elapsed)


# 10^6 s simulated: minutes of work, so only an interrupt ends these in time
LONG = ["experiment.duration_s=1000000"]


def ctrl_c_after(seconds):
    """Delivers a SIGINT-like interrupt to the main thread, as Ctrl-C does."""
    t = threading.Timer(seconds, _thread.interrupt_main)
    t.daemon = True
    t.start()
    return t


def test_ctrl_c_stops_a_long_run_in_memory():
    ctrl_c_after(0.3)
    with pytest.raises(KeyboardInterrupt):
        wallfollow.run(FIG5, overrides=LONG, logs=False)


def test_ctrl_c_stops_a_long_run_and_writes_nothing(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "keep.txt").write_text("already here")
    ctrl_c_after(0.3)
    with pytest.raises(KeyboardInterrupt):
        wallfollow.run(FIG5, out=out, overrides=LONG, logs=False, plots=False)
    assert [f.name for f in out.iterdir()] == ["keep.txt"]


def test_ctrl_c_stops_a_simulation_between_steps():
    sim = wallfollow.Simulation(FIG5)
    ctrl_c_after(0.3)
    with pytest.raises(KeyboardInterrupt):
        sim.step(10**8)
    done = sim.steps
    assert 0 < done < 10**8
    sim.step(1)  # still usable, the steps done kept
    assert sim.steps == done + 1


def test_sweep_runs_and_reads_results_as_a_dataframe(tmp_path):
    spec = DATA / "tiny-sweep.toml"
    s = wallfollow.sweep(spec, tmp_path / "py", jobs=2)
    assert (s.runs, s.ran, s.skipped, s.failed) == (4, 4, 0, 0)
    df = s.results
    assert isinstance(df, pd.DataFrame) and len(df) == 4
    assert set(df["robots.follower.track.mirror_filter"]) == {"none", "gated"}
    assert sorted(df["seed"]) == [1, 1, 2, 2]
    assert (df["status"] == "ok").all()
    # the CLI's sweep has the same results, metric for metric
    p = cli("sweep", str(spec), "--out", str(tmp_path / "cli"), "--jobs", "2")
    assert p.returncode == 0, p.stderr
    theirs = wallfollow.read_results(tmp_path / "cli")
    metrics = [c for c in theirs.columns if c.startswith(("leader.", "follower."))]
    assert len(metrics) > 10
    assert df[metrics].equals(theirs[metrics])
    # resumable: a second call runs nothing
    again = wallfollow.sweep(spec, tmp_path / "py", jobs=2)
    assert (again.ran, again.skipped) == (0, 4)
