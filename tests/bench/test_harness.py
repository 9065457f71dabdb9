"""fluidbench.bench.harness: the suite's jobs and seeds, the screened strict re-check (= the FCL-only one, also on paths
grazing a wall or a box), rows of failed runs, reproducibility of a whole command, provenance, and the overhead
measurement."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from fluidbench.bench.grading import recheck, recheck_fcl, strict_states
from fluidbench.bench.harness import failed_row
from fluidbench.bench.jobs import TIMING_COLUMNS, Job, SuiteConfig, jobs
from fluidbench.bench.results import to_frame
from fluidbench.cli import main
from fluidbench.planning.contract import Status
from fluidbench.planning.registry import resolve_presets
from fluidbench.world.exact_checker import pack_world, states_free
from fluidbench.world.geometry import clearance
from fluidbench.world.problem import Query, load_problem, load_problems, parse_problem
from fluidbench.world.scene import Scene, Wall
from tests import ROOT

PAPER_FILE = ROOT / "problems" / "paper_walls.toml"
PAPER = load_problem(PAPER_FILE)
BOX = load_problem(ROOT / "problems" / "examples" / "box_above.toml")
STRICT = 10.0
# three walls whose normals have both components (the paper's two walls are vertical: their y-normal is 0, and two
# walls make the normals array square, so mutations of the y coordinates or of a wall loop's bound would pass a
# test on them alone), an unequal-link arm
SLANTED = parse_problem({
    "name": "slanted", "arm": {"links": [1.0, 0.8, 0.6], "width": 0.05},
    "obstacles": [{"type": "wall", "point": [0.0, -1.2], "normal": [0.3, 1.0]},
                  {"type": "wall", "point": [1.1, 0.9], "normal": [-1.0, -0.6]},
                  {"type": "wall", "point": [0.0, 1.6], "normal": [0.2, -1.0]}],
    "queries": [{"name": "q", "start": [3.0, 3.0, 3.0], "goal": [2.9, 2.9, 2.9]}]})


def test_jobs_are_problem_major_with_presets_interleaved_and_seeded_from_the_base():
    problems = load_problems([PAPER_FILE, ROOT / "problems" / "free_space.toml"])
    presets = resolve_presets(["rrtconnect", "fluid"])
    config = SuiteConfig(runs=3, seed=7)
    all_jobs = list(jobs(problems, presets, config))
    assert len(all_jobs) == (2 + 1) * 2 * 3
    first = [(j.query.name, j.run, j.seed, j.preset.name) for j in all_jobs[:6]]
    assert first == [("paper", 0, 7, "rrtconnect"), ("paper", 0, 7, "fluid"), ("paper", 1, 8, "fluid"),
                     ("paper", 1, 8, "rrtconnect"), ("paper", 2, 9, "rrtconnect"), ("paper", 2, 9, "fluid")]
    assert [(j.problem.name, j.query.name) for j in all_jobs[::6]] == [
        ("paper_walls", "paper"), ("paper_walls", "alt_goal"), ("free_space", "paper")]
    assert len({j.key("s") for j in all_jobs}) == len(all_jobs)  # every run exactly once
    assert all_jobs[9].key("s") == ("s", "paper_walls", "alt_goal", "rrtconnect", 1)  # odd run: presets reversed


@pytest.mark.parametrize("bad", [dict(runs=0), dict(runs=1.5), dict(budget_s=0), dict(budget_s=math.inf),
                                 dict(seed=0), dict(grace_s=-1), dict(setup_timeout_s=0), dict(recheck_band_m=-1)])
def test_suite_config_rejects(bad):
    with pytest.raises(ValueError):
        SuiteConfig(**bad)


# --- the strict re-check ----------------------------------------------------------------------------------------

def _random_states(rng, problem, n):
    return rng.uniform(problem.bounds.lower, problem.bounds.upper, size=(n, problem.dof))


def test_strict_states_are_the_scenes_states_bit_for_bit():
    rng = np.random.default_rng(0)
    res = PAPER.resolution_rad / STRICT
    for _ in range(20):
        path = _random_states(rng, PAPER, rng.integers(2, 6)) * rng.uniform(0.001, 1.0)
        path[2 % len(path)] = path[1]  # a zero-length segment
        states, segment = strict_states(path, res)
        expected, seg = [path[0]], [0]
        for i in range(len(path) - 1):
            piece = Scene._segment(path[i], path[i + 1], res, include_start=False)
            expected += piece
            seg += [i] * len(piece)
        assert np.array_equal(states, np.array(expected)) and np.array_equal(segment, seg)


def _clearance(problem, Q):
    """The exact planar clearance (m): the independent truth the screen is held against."""
    return clearance(problem.arm, problem.obstacles, Q)


@pytest.mark.parametrize("problem", [PAPER, BOX, SLANTED], ids=["walls", "box", "slanted"])
@pytest.mark.parametrize("band", [0.02, 0.005])  # the re-check's own 1e-4: the grazing-path tests below
def test_the_screen_passes_only_states_clear_by_more_than_the_band(problem, band):
    """A state free in the world grown by ``band`` has clearance > band; one clear by more than band * sqrt(2) (a
    grown box's corner reaches that far; a grown wall exactly band) is free in it, so FCL sees only the rest."""
    rng = np.random.default_rng(1)
    states = _random_states(rng, problem, 4000)
    c = _clearance(problem, states)
    near = states[np.abs(c) < 4 * band]  # more states around the band, from small steps off the near ones
    states = np.vstack([states, near + rng.normal(scale=band, size=near.shape)])
    c = _clearance(problem, states)
    free = np.empty(len(states), dtype=np.bool_)
    states_free(states, pack_world(problem.arm, problem.obstacles, grow_m=band), free)
    assert np.all(c[free] > band)
    reach = band if all(isinstance(o, Wall) for o in problem.obstacles) else band * math.sqrt(2)
    assert np.all(free[c > reach + 1e-12])
    assert free.any() and (~free & (c > 0)).any()  # both sides of the band are in the sample


def _agree(problem, path):
    path = np.asarray(path, dtype=float)
    query = Query("q", path[0], path[-1])
    fast, slow = recheck(problem, query, path, STRICT), recheck_fcl(problem, query, path, STRICT)
    assert fast == slow, (path.tolist(), fast, slow)
    return fast


@pytest.mark.parametrize("problem, count", [(PAPER, 150), (BOX, 50)], ids=["walls", "box"])
def test_screened_recheck_agrees_with_fcl_on_random_paths(problem, count):
    rng = np.random.default_rng(2)
    pool = _random_states(rng, problem, 4000)
    near = pool[np.abs(_clearance(problem, pool)) < 0.05]  # states near contact
    verdicts = []
    for i in range(count):
        centre = near[i] if i % 2 else _random_states(rng, problem, 1)[0]
        path = centre + rng.normal(scale=rng.choice([0.05, 0.3, 1.0]), size=(rng.integers(2, 5), problem.dof))
        path = np.clip(path, problem.bounds.lower, problem.bounds.upper)
        verdicts.append(_agree(problem, path))
    valid = sum(v[0] for v in verdicts)
    assert 5 <= valid <= count - 5  # both valid and invalid paths were compared
    assert len({v[1] for v in verdicts if not v[0]}) >= 2  # and several first-invalid segments


def _graze(problem, q0, q1, target):
    """A state on the segment q0 -> q1 whose exact clearance is `target` m (q0 clear, q1 colliding)."""
    lo, hi = 0.0, 1.0
    for _ in range(64):
        mid = 0.5 * (lo + hi)
        if _clearance(problem, (q0 + mid * (q1 - q0))[None])[0] > target:
            lo = mid
        else:
            hi = mid
    return q0 + lo * (q1 - q0)


def _near_pair(rng, problem, pool):
    """(q0 clear by 1-5 cm, q1 colliding, q2 clear) within a few tenths of a radian of each other."""
    c = _clearance(problem, pool)
    for q0 in pool[(c > 0.01) & (c < 0.05)]:
        tries = q0 + rng.normal(scale=0.3, size=(50, problem.dof))
        ct = _clearance(problem, tries)
        if (ct < -0.005).any() and (ct > 0.01).any():
            return q0, tries[ct < -0.005][0], tries[ct > 0.01][0]
    raise AssertionError("no pair found")


@pytest.mark.parametrize("problem", [PAPER, BOX], ids=["walls", "box"])
def test_screened_recheck_agrees_with_fcl_on_grazing_paths(problem):
    rng = np.random.default_rng(3)
    targets = [1e-3, 1e-4, 5e-5, 1e-5, 1e-6, 1e-7, 1e-9, 0.0, -1e-9, -1e-7, -1e-6, -1e-5]
    valid_near = 0
    pool = _random_states(rng, problem, 4000)
    for _ in range(4):
        q0, q1, q2 = _near_pair(rng, problem, pool)
        for target in targets:
            g = _graze(problem, q0, q1, target)
            assert abs(_clearance(problem, g[None])[0] - target) < 1e-9
            for path in ([q0, g, q2], [q0, g], [g, q2], [q0, g, q0]):
                ok, _ = _agree(problem, path)
                valid_near += ok and target < 1e-4
    assert valid_near > 0  # paths passing within the band were judged valid by FCL itself


def test_screened_recheck_calls_fcl_only_near_contact():
    planner = resolve_presets(["rrtconnect"])[0].build()
    planner.setup(PAPER)
    query = PAPER.query("paper")
    path = planner.solve(query, 1.0, 5).path
    states = len(strict_states(path, PAPER.resolution_rad / STRICT)[0])
    PAPER.scene.reset_checks()
    assert recheck(PAPER, query, path, STRICT) == (True, "")
    fast_checks = PAPER.scene.checks
    PAPER.scene.reset_checks()
    assert recheck_fcl(PAPER, query, path, STRICT) == (True, "")
    assert PAPER.scene.checks == states > 1000 and fast_checks < 0.05 * states


def test_recheck_preconditions():
    q = PAPER.query("paper")
    line = np.linspace(q.start, q.goal, 5)
    for check in (recheck, recheck_fcl):
        assert check(PAPER, q, None, STRICT) == (False, "no path")
        assert check(PAPER, q, line[1:], STRICT) == (False, "path does not start at the start")
        assert check(PAPER, q, line[:-1], STRICT) == (False, "path does not end at the goal")
        outside = line.copy()
        outside[2, 0] = 4.0
        assert check(PAPER, q, outside, STRICT) == (False, "path leaves the joint bounds")
        assert check(PAPER, q, line, STRICT) == (False, "collision on segment 0 at the strict resolution")
        nan = line.copy()
        nan[2, 1] = np.nan
        assert check(PAPER, q, nan, STRICT)[0] is False
    free = load_problem(ROOT / "problems" / "free_space.toml")
    assert recheck(free, free.queries[0], line, STRICT) == (True, "")


def test_failed_row_has_nan_metrics_and_na_booleans():
    preset = resolve_presets(["rrtconnect"])[0]
    job = Job(PAPER, PAPER.queries[0], preset, 3, 4)
    row = failed_row(job, SuiteConfig(suite="x"), Status.CRASH, "boom", {"setup_s": 0.5})
    frame = to_frame([row])
    assert frame.at[0, "status"] == "CRASH" and frame.at[0, "message"] == "boom" and frame.at[0, "seed"] == 4
    assert frame.at[0, "setup_s"] == 0.5 and frame.at[0, "solved"] is np.False_ or frame.at[0, "solved"] is False
    assert math.isnan(frame.at[0, "path_length"]) and math.isnan(frame.at[0, "time_s"])
    assert pd.isna(frame.at[0, "valid"]) and pd.isna(frame.at[0, "valid_simplified"])


def test_rows_carry_the_querys_tier_as_text_and_na_without_one():
    preset = resolve_presets(["rrtconnect"])[0]
    small = Query("small", np.full(3, -1.5), [-1.2, -1.5, -1.7], True, "trivial", [np.full(3, -1.5), [-1.2, -1.5, -1.7]])
    rows = [failed_row(Job(PAPER, query, preset, 0, 1), SuiteConfig(), Status.CRASH, "x")
            for query in (small, PAPER.queries[0])]
    frame = to_frame(rows)
    assert str(frame["tier"].dtype) == "string" and frame.at[0, "tier"] == "trivial" and pd.isna(frame.at[1, "tier"])


# --- a whole command, twice --------------------------------------------------------------------------------------

def test_same_command_twice_gives_the_same_table(tmp_path, capsys):
    frames, paths = [], []
    for i in range(2):
        out = tmp_path / f"out{i}"
        assert main(["run", "--problems", str(PAPER_FILE), "--planners", "rrtconnect,fluid", "--runs", "2",
                     "--budget", "0.5", "--out", str(out)]) == 0
        frames.append(pd.read_parquet(out / "runs.parquet"))
        paths.append(pd.read_parquet(out / "paths.parquet"))
    capsys.readouterr()
    a, b = frames
    assert len(a) == 8 and (a["status"] == "EXACT_SOLUTION").all() and a["valid"].all()
    assert a["process_s"].notna().all() and ((a["process_s"] > 0) == (a["process_runs_before"] == 0)).all()
    assert sorted(a["process_runs_before"]) == [0, 0, 1, 1, 2, 2, 3, 3]  # a process per preset, four runs each
    assert (a["seed"] == 1 + a["run"]).all()
    timing = [c for c in TIMING_COLUMNS if c in a.columns]
    pd.testing.assert_frame_equal(a.drop(columns=timing), b.drop(columns=timing))
    for col in ("path_length", "path_length_simplified", "checks", "clearance_min", "info", "message"):
        assert a[col].tolist() == b[col].tolist()
    assert [np.vstack(p).tolist() for p in paths[0]["path"]] == [np.vstack(p).tolist() for p in paths[1]["path"]]
    assert a.loc[a["preset"] == "rrtconnect", "path_length"].nunique() > 1  # the seeds do differ

    meta = json.loads((tmp_path / "out0" / "meta.json").read_text())
    for key in ("versions", "git_sha", "git_dirty", "host", "cpu", "started", "finished", "command", "files",
                "settings", "executor", "sessions"):
        assert key in meta, key
    assert meta["versions"]["ompl"] and meta["versions"]["python-fcl"] and meta["versions"]["numpy"]
    assert meta["command"].startswith("fluidbench run --problems ") and "--planners rrtconnect,fluid" in meta["command"]
    assert {Path(f).name for f in meta["files"]} == {"paper_walls.toml", "rrtconnect.toml", "fluid.toml"}
    assert all(len(h) == 64 for h in meta["files"].values())
    assert meta["started"] < meta["finished"] and meta["status_counts"] == {"EXACT_SOLUTION": 8}
    assert meta["executor"]["worker_env"]["OMP_NUM_THREADS"] == "1"


def test_rows_say_which_checker_and_resolution_planned_and_what_the_fluid_planner_did():
    from fluidbench.bench.harness import execute

    config = SuiteConfig(runs=1, budget_s=1.0, simplify_time_s=0.05)
    query = PAPER.query("paper")
    rows = {}
    for preset in resolve_presets(["rrtconnect_exact@ompl", "rrtconnect", "fluid"]):
        rows[preset.name] = execute(Job(PAPER, query, preset, 0, 1), config)
    coarse, fcl, fluid = rows["rrtconnect_exact@ompl"], rows["rrtconnect"], rows["fluid"]
    assert coarse["checker"] == "exact" and coarse["resolution_rad"] == pytest.approx(0.02 * math.pi * math.sqrt(3))
    assert fcl["checker"] == "fcl" and fcl["resolution_rad"] == PAPER.resolution_rad
    assert coarse["strict_resolution_rad"] == fcl["strict_resolution_rad"] == PAPER.resolution_rad / 10  # one judge
    assert coarse["checks"] < fcl["checks"]  # fewer states per edge at the coarse resolution
    assert fluid["checker"] == "exact" and fluid["field_evals"] > 0 and fluid["models"] >= 4
    assert coarse["field_evals"] is None and coarse["models"] is None
    frame = to_frame(list(rows.values()))
    assert frame["field_evals"].isna().sum() == 2 and list(frame["checker"]) == ["exact", "fcl", "exact"]
