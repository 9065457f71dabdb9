"""`fluidbench dynamic`: the episodes table has exactly the documented columns, trajectories re-check, resume does not
repeat episodes, a failing episode does not stop the suite, and bad flags are one-line errors (exit 2)."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from fluidbench.bench.dynamic import recheck_trajectory
from fluidbench.bench.episodes import EPISODE_COLUMNS, EPISODE_KEY
from fluidbench.cli import main
from fluidbench.world.problem import load_problem
from tests.conftest import moving_scene

WALLS = """
[[obstacles]]
type = "wall"
point = [1.6, 0.0]
normal = [-1.0, 0.0]
[obstacles.motion]
type = "oscillate"
axis = [1.0, 0.0]
amplitude = 0.2
period = 2.0
[[obstacles]]
type = "wall"
point = [-1.5, 0.0]
normal = [1.0, 0.0]
[obstacles.motion]
type = "linear"
velocity = [0.1, 0.0]
yaw_rate = 0.05
"""
"""Two moving walls: one oscillating in front of the arm, one behind it closing in at 0.1 m/s and turning."""
SCENE = moving_scene(WALLS, 0.6, [-1.5707963267948966] * 3, [-1.3] * 3, query="short")


@pytest.fixture(scope="module")
def result(dynamic_folder):
    return dynamic_folder(SCENE, "--planners", "fluid,rrtconnect_exact,rrtconnect", "--latency", "none",
                          "--speed-scale", "1,2")


def test_tables_have_the_documented_columns(result):
    problem, out, _ = result
    episodes = pd.read_parquet(out / "episodes.parquet")
    assert tuple(episodes.columns) == EPISODE_COLUMNS
    assert tuple(pd.read_csv(out / "episodes.csv").columns) == EPISODE_COLUMNS
    # fluid: one reactive episode per scale; each OMPL preset under both policies
    assert len(episodes) == 2 * (1 + 2 + 2)
    assert set(episodes.policy) == {"reactive", "every-tick", "on-invalid"}
    assert set(episodes.outcome) <= {"reached", "collision", "timeout", "error"}
    assert (episodes.success == (episodes.outcome == "reached")).all()
    assert episodes.loc[episodes.preset == "fluid", "replans"].isna().all()
    meta = json.loads((out / "meta.json").read_text())
    assert meta["finished"] and meta["runs_stored"] == len(episodes)


def test_trajectories_are_every_tick_and_recheck_to_the_outcome(result):
    problem, out, _ = result
    episodes = pd.read_parquet(out / "episodes.parquet")
    trajectories = pd.read_parquet(out / "trajectories.parquet")
    assert tuple(trajectories.columns) == (*EPISODE_KEY, "t", "q")
    p = load_problem(problem)
    merged = episodes.merge(trajectories, on=list(EPISODE_KEY))
    assert len(merged) == len(episodes)
    for row in merged.itertuples():
        t, q = np.asarray(row.t), np.stack(row.q)
        assert len(t) == row.ticks + 1 and np.all(np.diff(t) > 0)
        assert np.all(np.max(np.abs(np.diff(q, axis=0)), axis=1) <= row.max_joint_speed * row.period_s + 1e-12)
        hit = recheck_trajectory(p, t, q, row.speed_scale)
        assert (hit is not None) == (row.outcome == "collision")


def test_resume_runs_nothing_twice(result):
    problem, out, args = result
    before = (out / "episodes.jsonl").read_bytes()
    assert main([*args, "--resume"]) == 0
    assert (out / "episodes.jsonl").read_bytes() == before
    assert len(pd.read_parquet(out / "episodes.parquet")) == 10


def test_a_failing_episode_is_a_row(dynamic_folder):
    # the wall closes in until link 1 reaches it: the paper preset's model fails (the fluid preset models link 1's
    # reach as a slab of theta_1 since issue 9, and reaches the goal here)
    closing = SCENE.replace('type = "oscillate"\naxis = [1.0, 0.0]\namplitude = 0.2\nperiod = 2.0',
                            'type = "waypoints"\ntimes = [0.0, 0.2]\npoints = [[1.6, 0.0], [0.9, 0.0]]')
    assert closing != SCENE
    _, out, _ = dynamic_folder(closing, "--planners", "fluid_paper", "--latency", "none")
    row = pd.read_parquet(out / "episodes.parquet").iloc[0]
    assert row.outcome == "error" and row.message.startswith("model not applicable: ")


@pytest.mark.parametrize("flags, message", [
    (["--speed-scale", "1,fast"], "--speed-scale: expected comma-separated numbers"),
    (["--speed-scale", "0"], "--speed-scale: every scale must be a finite number > 0"),
    (["--policies", "sometimes"], "--policies: unknown policy 'sometimes'"),
    (["--planners", "nope"], "--planners: unknown preset 'nope'"),
    (["--runs", "0"], "--runs: must be an integer >= 1"),
    (["--executor", "inline", "--jobs", "2"], "--jobs: the inline executor runs one episode at a time"),
])
def test_bad_flags_are_one_line_errors(tmp_path, capsys, flags, message):
    scene = tmp_path / "tiny.toml"
    scene.write_text(SCENE)
    out = tmp_path / "out"
    assert main(["dynamic", "--problems", str(scene), "--out", str(out), *flags]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and not out.exists()


def test_a_speed_scale_that_covers_the_base_is_bad_input(tmp_path, capsys):
    scene = tmp_path / "tiny.toml"  # the left wall (0.1 m/s) stays 1.44 m from the base within 0.6 s; at 40x not
    scene.write_text(SCENE)
    out = tmp_path / "out"
    assert main(["dynamic", "--problems", str(scene), "--out", str(out), "--speed-scale", "1,40"]) == 2
    err = capsys.readouterr().err
    assert "obstacles[1].motion: at --speed-scale 40 the obstacle covers the base" in err and not out.exists()


def _faulty_preset(directory, cls):
    from fluidbench.planning.registry import load_preset

    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f"{cls.lower()}.toml"
    path.write_text(f'description = "faulty reactive planner {cls}"\nimpl = "tests.faulty_planners:{cls}"\n')
    return load_preset(path)


def test_a_crashing_or_hanging_episode_is_an_error_row_and_the_others_stand(tmp_path):
    # process executor: every episode in a forked process of a worker server (fluidbench.bench.executor)
    from fluidbench.bench.episodes import DynamicConfig, run_dynamic
    from fluidbench.planning.registry import resolve_presets

    scene = tmp_path / "tiny.toml"
    scene.write_text(SCENE)
    problem = load_problem(scene)
    presets = [_faulty_preset(tmp_path / "presets", "SegfaultsMidEpisode"), resolve_presets(["fluid"])[0],
               _faulty_preset(tmp_path / "presets", "HangsMidEpisode")]
    config = DynamicConfig(latency="none", episode_limit_s=3.0)
    episodes = run_dynamic(tmp_path / "out", [problem], presets, config).set_index("preset")
    assert len(episodes) == 3
    crashed, hung, fine = (episodes.loc[name] for name in ("segfaultsmidepisode", "hangsmidepisode", "fluid"))
    assert crashed.outcome == "error" and crashed.message.startswith(
        "CRASH: worker process crashed in solve: killed by SIGSEGV"), crashed.message
    assert hung.outcome == "error" and hung.message.startswith("TIMEOUT: killed after "), hung.message
    assert fine.outcome == "reached"
    # the same episode in this process (--executor inline) gives the same trajectory (latency none: reproducible)
    inline = run_dynamic(tmp_path / "inline", [problem], presets[1:2], config, executor="inline")
    assert inline.iloc[0].outcome == "reached" and inline.iloc[0].ticks == fine.ticks
    a, b = (pd.read_parquet(d / "trajectories.parquet") for d in (tmp_path / "out", tmp_path / "inline"))
    a = a[a.preset == "fluid"].iloc[0]
    assert np.array_equal(np.stack(a.q), np.stack(b.iloc[0].q))
