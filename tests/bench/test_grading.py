"""The harness grades what planners return: deliberately wrong paths, all claimed as EXACT_SOLUTION, run through
harness.execute and graded invalid with the reason; a valid path graded valid; the check counter per solve; the
fluid planner's collision-checked final hop. Truth comes from FCL (Scene at the stated resolutions) and from
analytic geometry, never from the code under test."""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from fluidbench.bench.grading import ENDPOINT_TOL_RAD, recheck, recheck_fcl, strict_states
from fluidbench.bench.harness import evaluate, execute
from fluidbench.bench.jobs import TIMING_COLUMNS, Job, SuiteConfig
from fluidbench.bench.metrics import path_metrics, smoothness
from fluidbench.bench.results import to_frame
from fluidbench.planning.contract import PlanResult, Status
from fluidbench.planning.registry import Preset, load_preset
from fluidbench.world.geometry import clearance, collides
from fluidbench.world.problem import Problem, Query, load_problem, parse_problem
from tests import ROOT

PAPER = load_problem(ROOT / "problems" / "paper_walls.toml")
FREE = load_problem(ROOT / "problems" / "free_space.toml")
CONFIG = SuiteConfig(suite="grading", runs=1, budget_s=1.0, simplify_time_s=0.1)
STRICT_RES = 0.001  # rad: the default planning resolution 0.01 over the default strict factor 10

# The corner scene: the 3R arm (links 1 m, width 0.04 m) with theta_1 = theta_2 = 0, so joint 3 sits at (2, 0) and
# only link 3 moves. A square box turned 45 degrees points one corner at joint 3 from straight above, RHO m away.
# In link 3's frame the corner is at RHO (cos phi, sin phi), phi = pi/2 - theta_3; it is inside the link rectangle
# [0, 1] x [-w/2, w/2] iff RHO cos phi <= 1 and RHO |sin phi| <= w/2, i.e. |phi| in [acos(1/RHO), asin(w/(2 RHO))] =
# [0.01732, 0.01999] rad: two windows 0.0027 rad wide, narrower than the 0.01 rad planning resolution.
RHO = 1.00015
HALF_SWING = 0.024  # theta_3 = pi/2 -+ 0.024: the 0.048 rad segment has 5 planning steps of 0.0096 rad at
# phi = 0, +-0.0048, +-0.0144, +-0.024, all outside both windows; the strict steps (<= 0.001 rad) fall inside them
UP = math.pi / 2
SIDE = 0.2


def corner_problem() -> Problem:
    """The corner scene with a query that clips the corner ("clip") and one that turns away from it ("clear")."""
    data = {
        "name": "corner", "arm": {"links": [1.0, 1.0, 1.0], "width": 0.04},
        "obstacles": [{"type": "box", "center": [2.0, RHO + SIDE / math.sqrt(2.0)], "size": [SIDE, SIDE],
                       "yaw": math.pi / 4}],
        "queries": [{"name": "clip", "start": [0.0, 0.0, UP - HALF_SWING], "goal": [0.0, 0.0, UP + HALF_SWING]},
                    {"name": "clear", "start": [0.0, 0.0, UP - HALF_SWING], "goal": [0.0, 0.0, UP - 0.5]}],
    }
    return parse_problem(data)


CORNER = corner_problem()


def preset(directory: Path, cls: str, params: dict[str, Any] | None = None, impl: str | None = None) -> Preset:
    """A preset file for tests.faulty_planners.<cls> (or ``impl``) in directory, loaded."""
    lines = [f'description = "grading test planner {cls}"', f'impl = "{impl or "tests.faulty_planners:" + cls}"']
    if params:
        lines.append("[params]")
        lines += [f"{key} = {value!r}" for key, value in params.items()]
    path = directory / f"{cls.lower()}.toml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return load_preset(path)


def run(problem: Problem, query: str, planner: Preset, config: SuiteConfig = CONFIG) -> dict[str, Any]:
    """One run through the real harness (seed, setup, timed solve, grading) in this process: its row."""
    return execute(Job(problem, problem.query(query), planner, 0, 1), config)


def assert_invalid(row: dict[str, Any], message: str) -> None:
    """The planner claimed an exact solution; the harness graded it invalid, saying why."""
    assert row["status"] == "EXACT_SOLUTION" and row["solved"] is True, row["message"]
    assert row["valid"] is False
    assert row["recheck_message"] == message


# --- wrong paths ------------------------------------------------------------------------------------------------

def test_path_straight_through_a_wall_is_invalid(tmp_path: Path) -> None:
    row = run(PAPER, "paper", preset(tmp_path, "Straight"))
    assert_invalid(row, "collision on segment 0 at the strict resolution")
    # truth: halfway all links point along +x, the tip at x = 3 m is beyond the wall at x = 1.25 m
    middle = 0.5 * (PAPER.query("paper").start + PAPER.query("paper").goal)
    assert np.allclose(middle, 0.0) and collides(PAPER.arm, PAPER.obstacles, middle[None])[0]
    assert row["valid_simplified"] is False  # a two-waypoint path is simplified to itself


def test_corner_scene_is_the_documented_geometry() -> None:
    """The windows of the corner scene, from the analytic formula and from the exact planar clearance."""
    lo, hi = math.acos(1.0 / RHO), math.asin(0.02 / RHO)
    assert 0.0144 < lo < hi < 0.024 and hi - lo > 2 * STRICT_RES
    for phi in (-0.5 * (lo + hi), 0.5 * (lo + hi)):
        assert clearance(CORNER.arm, CORNER.obstacles, np.array([[0.0, 0.0, UP - phi]]))[0] < 0.0
    for phi in (0.0, 0.0048, 0.0144, 0.024, -0.0048, -0.0144, -0.024):
        assert clearance(CORNER.arm, CORNER.obstacles, np.array([[0.0, 0.0, UP - phi]]))[0] > 0.0


def test_crossing_thinner_than_the_planning_resolution_is_caught_only_by_the_strict_recheck(tmp_path: Path) -> None:
    query = CORNER.query("clip")
    path = np.vstack([query.start, query.goal])
    assert CORNER.resolution_rad == 0.01
    assert CORNER.scene.path_valid(path, CORNER.resolution_rad)  # FCL at the planning resolution: valid
    assert CORNER.scene.first_invalid(path, STRICT_RES) == 0  # FCL at the strict resolution: it clips the corner
    assert recheck(CORNER, query, path, 1.0) == (True, "")  # a strict factor of 1 would miss it
    row = run(CORNER, "clip", preset(tmp_path, "Straight"))
    assert row["strict_resolution_rad"] == pytest.approx(STRICT_RES)
    assert_invalid(row, "collision on segment 0 at the strict resolution")


def test_path_not_starting_at_the_start_is_invalid(tmp_path: Path) -> None:
    row = run(CORNER, "clear", preset(tmp_path, "WrongStart"))
    assert_invalid(row, "path does not start at the start")
    path = np.asarray(row["path"])
    assert abs(path[0, -1] - CORNER.query("clear").start[-1]) == pytest.approx(1e-3)
    assert CORNER.scene.path_valid(path, STRICT_RES)  # collision-free: the start is its only fault


def test_path_stopping_short_of_the_goal_is_invalid(tmp_path: Path) -> None:
    row = run(CORNER, "clear", preset(tmp_path, "StopsShort"))
    assert_invalid(row, "path does not end at the goal")
    path = np.asarray(row["path"])
    assert np.linalg.norm(path[-1] - CORNER.query("clear").goal) == pytest.approx(0.238)
    assert CORNER.scene.path_valid(path, STRICT_RES)


def test_path_leaving_the_joint_bounds_is_invalid(tmp_path: Path) -> None:
    row = run(CORNER, "clear", preset(tmp_path, "LeavesBounds"))
    assert_invalid(row, "path leaves the joint bounds")
    path = np.asarray(row["path"])
    assert path[:, -1].min() == pytest.approx(-math.pi - 0.1)
    assert CORNER.scene.path_valid(path, STRICT_RES)


def test_nan_waypoint_is_graded_invalid_not_aborted(tmp_path: Path) -> None:
    row = run(CORNER, "clear", preset(tmp_path, "NanWaypoint"))
    assert_invalid(row, "path has a non-finite waypoint")
    assert np.isnan(np.asarray(row["path"], dtype=float)).sum() == 1
    frame = to_frame([row])  # the row fits the table: no metrics of a non-finite path, NA for its simplification
    assert frame.at[0, "status"] == "EXACT_SOLUTION" and not frame.at[0, "valid"]
    assert math.isnan(frame.at[0, "path_length"]) and math.isnan(frame.at[0, "clearance_min"])
    assert frame.at[0, "recheck_s"] >= 0.0


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("where", [0, 1, 2])
@pytest.mark.parametrize("check", [recheck, recheck_fcl])
def test_non_finite_waypoint_anywhere(check, where: int, bad: float) -> None:
    query = FREE.query("paper")
    path = np.linspace(query.start, query.goal, 3)
    assert check(FREE, query, path, 10.0) == (True, "")
    path[where, 1] = bad
    assert check(FREE, query, path, 10.0) == (False, "path has a non-finite waypoint")


@pytest.mark.parametrize("check", [recheck, recheck_fcl])
def test_endpoint_and_bounds_tolerances(check) -> None:
    """Within ENDPOINT_TOL_RAD (inclusive) of the start, goal and bounds is accepted; 1.5x beyond it is not."""
    query = Query("zero", np.zeros(3), np.array([0.5, 0.5, 0.0]))
    line = np.linspace(query.start, query.goal, 3)
    lower, upper = FREE.bounds.lower, FREE.bounds.upper

    def graded(index: int, joint: int, value: float) -> tuple[bool, str]:
        path = line.copy()
        path[index, joint] = value
        return check(FREE, query, path, 10.0)

    assert graded(0, 2, ENDPOINT_TOL_RAD) == (True, "")  # start 0 + tol: exactly at the tolerance
    assert graded(0, 2, -1.5 * ENDPOINT_TOL_RAD) == (False, "path does not start at the start")
    assert graded(2, 2, ENDPOINT_TOL_RAD) == (True, "")  # goal 0 + tol
    assert graded(2, 2, 1.5 * ENDPOINT_TOL_RAD) == (False, "path does not end at the goal")
    assert graded(1, 1, lower[1] - ENDPOINT_TOL_RAD) == (True, "")
    assert graded(1, 1, lower[1] - 1.5 * ENDPOINT_TOL_RAD) == (False, "path leaves the joint bounds")
    assert graded(1, 0, upper[0] + ENDPOINT_TOL_RAD) == (True, "")
    assert graded(1, 0, upper[0] + 1.5 * ENDPOINT_TOL_RAD) == (False, "path leaves the joint bounds")
    assert check(FREE, query, line[:0], 10.0) == (False, "no path")


# --- right paths and the harness's own counters -----------------------------------------------------------------

def test_valid_path_is_graded_valid_with_its_metrics(tmp_path: Path) -> None:
    row = run(CORNER, "clear", preset(tmp_path, "Straight"))
    query = CORNER.query("clear")
    path = np.vstack([query.start, query.goal])
    assert CORNER.scene.path_valid(path, STRICT_RES)  # truth: FCL at the strict resolution
    assert row["status"] == "EXACT_SOLUTION" and row["valid"] is True and row["recheck_message"] == ""
    assert row["valid_simplified"] is True and row["problem_file"] is None  # the corner problem has no file
    swing = 0.5 - HALF_SWING  # only theta_3 moves
    assert row["path_length"] == pytest.approx(swing) and row["path_length_simplified"] == pytest.approx(swing)
    assert row["ee_path_length"] == pytest.approx(swing, rel=1e-3)  # link 3's 1 m tip sweeps an arc of `swing`
    assert row["waypoints"] == 2 and row["smoothness"] == 0.0 and row["smoothness_simplified"] == 0.0
    # the nearest state is the start (link 3 turns away from the corner): FCL's distance there = the planar one
    assert row["clearance_min"] == pytest.approx(clearance(CORNER.arm, CORNER.obstacles, query.start[None])[0],
                                                 abs=1e-6)
    assert 0.0 < row["clearance_min"] < 0.004  # below the corner's 0.004 m offset from link 3's long side
    assert 0.0 <= row["recheck_s"] < 10.0 and 0.0 <= row["simplify_s"] < 10.0


def test_check_counter_is_reset_for_every_solve(tmp_path: Path) -> None:
    from tests.faulty_planners import CountsChecks

    counting = preset(tmp_path, "CountsChecks")
    first, second = run(CORNER, "clear", counting), run(CORNER, "clear", counting)
    assert first["checks"] == second["checks"] == CountsChecks.CHECKS  # not the setup's check, not the first's


def test_fluid_final_hop_to_the_goal_is_collision_checked(tmp_path: Path) -> None:
    """With a 1.5 rad goal tolerance the integration stops where the straight hop to the goal (pi/2, pi/2, 0: links 1
    and 2 up, link 3 to the right) crosses a wall: the planner must not return that hop as an exact solution."""
    fluid = preset(tmp_path, "fluid_wide_tolerance", {"goal_tolerance_rad": 1.5},
                   impl="fluidbench.planning.fluid:FluidPlanner")
    goal = np.array([math.pi / 2, math.pi / 2, 0.0])
    problem = dataclasses.replace(PAPER, queries=(Query("hop", PAPER.query("paper").start, goal),))
    row = run(problem, "hop", fluid, SuiteConfig(budget_s=5.0, simplify_time_s=0.1))
    last = np.asarray(row["path"])[-1]
    assert 0.02 < np.linalg.norm(last - goal) <= 1.5  # stopped within the tolerance, short of the goal
    hop = np.linspace(last, goal, 200)
    assert collides(PAPER.arm, PAPER.obstacles, hop).any()  # truth: the hop crosses a wall
    assert not PAPER.scene.motion_valid(last, goal)
    assert row["status"] == "APPROXIMATE_SOLUTION" and row["message"] == "final hop to the goal collides"
    assert row["solved"] is False and "valid" not in row


def test_one_waypoint_path_is_checked_as_one_state() -> None:
    """A query whose start is its goal: the one-waypoint path is that state, valid here, and FCL agrees."""
    start = CORNER.query("clip").start
    query = Query("stay", start, start)
    states, segment = strict_states(start[None], STRICT_RES)
    assert states.tolist() == [start.tolist()] and segment.tolist() == [0]
    assert CORNER.scene.path_valid(start[None], STRICT_RES)
    assert recheck(CORNER, query, start[None], 10.0) == recheck_fcl(CORNER, query, start[None], 10.0) == (True, "")


def test_strict_states_of_segments_shorter_than_the_strict_step() -> None:
    """One strict step ends exactly on the waypoint, not on a + 1.0 (b - a) (which differs here by rounding); a
    zero-length segment adds no state; a segment of 1.5 steps has two, the first halfway."""
    a, b = 1e-5, -2e-5
    assert a + 1.0 * (b - a) != b  # binary rounding: the case the exact end exists for
    d = b + 1.5 * STRICT_RES
    path = np.array([[0.0, 0.0, a], [0.0, 0.0, b], [0.0, 0.0, b], [0.0, 0.0, d]])
    states, segment = strict_states(path, STRICT_RES)
    assert segment.tolist() == [0, 0, 2, 2]
    assert states[:2].tolist() == path[:2].tolist() and states[3].tolist() == path[3].tolist()  # bit for bit
    assert states[2].tolist() == pytest.approx([0.0, 0.0, 0.5 * (b + d)], abs=1e-15)


def test_rows_copy_what_the_planner_reported_and_time_the_solve(tmp_path: Path) -> None:
    """Every column of the row from the job, the config and the result, and the harness's own timings: the solve
    spins Reports.SPIN_S of CPU and then sleeps Reports.SLEEP_S, so time_s covers both and cpu_s only the spin."""
    from tests.faulty_planners import Reports

    reports = preset(tmp_path, "Reports", {"note": "n"})
    query = FREE.query("paper")
    config = SuiteConfig(suite="rows", runs=1, budget_s=2.5, strict_factor=4.0, simplify_time_s=0.1,
                         metric_step_rad=0.3)
    while time.process_time() < 1.0:  # a process with CPU time behind it: cpu_s must be the solve's share alone
        pass
    row = execute(Job(FREE, query, reports, 2, 5), config)
    assert {k: row[k] for k in ("suite", "family", "problem", "query", "solvable", "preset", "planner", "params",
                                "seed", "run", "checker", "budget_s", "problem_file")} == {
        "suite": "rows", "family": "paper", "problem": "free_space", "query": "paper", "solvable": None,
        "preset": "reports", "planner": "tests.faulty_planners:Reports", "params": '{"note": "n"}', "seed": 5,
        "run": 2, "checker": "none", "budget_s": 2.5, "problem_file": str(ROOT / "problems" / "free_space.toml")}
    assert row["resolution_rad"] == FREE.resolution_rad and row["strict_resolution_rad"] == FREE.resolution_rad / 4
    assert row["status"] == "EXACT_SOLUTION" and row["solved"] is True and row["message"] == "reported"
    assert row["first_solution_s"] == 0.05 and row["progress"] == "[[0.01, 2.0], [0.02, 1.5]]"
    # info: sorted keys, the numpy integer as a float; the solve saw the job's seed and the config's budget
    assert row["info"] == '{"budget_s": 2.5, "field_evals": 12.0, "models": 3, "seed": 5}'
    assert row["field_evals"] == 12 and row["models"] == 3
    assert row["path"] == [query.start.tolist(), query.goal.tolist()]
    assert row["valid"] is True and row["recheck_message"] == "" and row["valid_simplified"] is True
    assert row["path_length"] == pytest.approx(math.pi * math.sqrt(3.0))
    coarse = path_metrics(FREE, np.asarray(row["path"]), step=0.3)  # metrics at the config's step, not the default
    assert row["ee_path_length"] == coarse["ee_path_length"] != path_metrics(FREE, np.asarray(row["path"]))[
        "ee_path_length"]
    assert row["checks"] == 0  # nothing was checked during the solve
    for column in ("time_s", "cpu_s", "setup_s", "recheck_s", "simplify_s"):
        assert 0.0 <= row[column] < 60.0, column
    assert row["time_s"] >= Reports.SPIN_S + Reports.SLEEP_S
    assert Reports.SPIN_S <= row["cpu_s"] < row["time_s"] - 0.5 * Reports.SLEEP_S
    assert set(TIMING_COLUMNS) - {"process_s", "process_runs_before"} <= set(row)  # (the executor's)


@pytest.mark.parametrize("cls, message", [("RaisesInSolve", "RuntimeError: deliberate failure in solve"),
                                          ("WrongReturn", "TypeError: solve returned str, not a PlanResult")])
def test_a_failing_solve_is_an_abort_row_with_its_text(tmp_path: Path, cls: str, message: str) -> None:
    row = run(CORNER, "clear", preset(tmp_path, cls))
    assert row["status"] == "ABORT" and row["solved"] is False and row["message"] == message
    assert "valid" not in row and row["path"] is None
    assert 0.0 <= row["time_s"] < 60.0 and 0.0 <= row["cpu_s"] < 60.0 and row["checks"] == 0
    frame = to_frame([row])
    assert math.isnan(frame.at[0, "path_length"]) and math.isnan(frame.at[0, "clearance_min"])  # NaN, never 0


def test_unsolved_results_are_recorded_not_graded(tmp_path: Path) -> None:
    """An approximate solution keeps its path but is not graded; an exact solution without a path keeps its
    status (it is not turned into a harness failure) and has no verdict: valid is NA, metrics NaN."""
    approximate = run(CORNER, "clear", preset(tmp_path, "Approximate"))
    query = CORNER.query("clear")
    assert approximate["status"] == "APPROXIMATE_SOLUTION" and approximate["solved"] is False
    assert approximate["message"] == "approximate" and approximate["path"] == [query.start.tolist(),
                                                                             query.goal.tolist()]
    pathless = run(CORNER, "clear", preset(tmp_path, "ExactWithoutPath"))
    assert pathless["status"] == "EXACT_SOLUTION" and pathless["path"] is None and pathless["message"] == ""
    for row in (approximate, pathless):
        assert not {"valid", "recheck_message", "recheck_s", "path_length", "simplify_s"} & set(row)
    frame = to_frame([approximate, pathless])
    assert frame["valid"].isna().all() and frame["path_length"].isna().all()


def test_valid_simplified_grades_the_simplified_path(tmp_path: Path) -> None:
    """start -> theta_3 = pi/2 + HALF_SWING -> goal on the corner scene: the first segment is the sub-resolution
    corner clip (invalid at the strict resolution), the planning-resolution simplifier shortcuts it to the straight
    start -> goal (valid): valid False, valid_simplified True, and the metrics of both paths are those paths'."""
    detour = np.array([0.0, 0.0, UP + HALF_SWING])
    query = CORNER.query("clear")
    path, straight = np.vstack([query.start, detour, query.goal]), np.vstack([query.start, query.goal])
    assert CORNER.scene.first_invalid(path, STRICT_RES) == 0 and CORNER.scene.path_valid(straight, STRICT_RES)
    row = run(CORNER, "clear", preset(tmp_path, "Detour", {"detour": detour.tolist()}))
    assert_invalid(row, "collision on segment 0 at the strict resolution")
    assert row["valid_simplified"] is True
    assert row["path_length"] == pytest.approx(2 * HALF_SWING + (0.5 + HALF_SWING))  # over the corner and back
    assert row["path_length_simplified"] == pytest.approx(0.5 - HALF_SWING) and row["waypoints"] == 3
    assert row["smoothness_simplified"] == 0.0 and row["smoothness_raw"] == smoothness(path) == 0.0
    assert 0.0 <= row["simplify_s"] < 60.0


def test_the_configured_band_reaches_both_rechecks() -> None:
    """With recheck_band_m = inf every strict state goes to FCL, in the re-check of the path and of its
    simplification (a two-waypoint path is its own); the default band sends none of this clear path's states."""
    query = CORNER.query("clear")
    path = np.vstack([query.start, query.goal])
    job = Job(CORNER, query, load_preset(ROOT / "planners" / "rrtconnect.toml"), 0, 1)
    states = len(strict_states(path, STRICT_RES)[0])
    for band, checks in ((math.inf, 2 * states), (CONFIG.recheck_band_m, 0)):
        CORNER.scene.reset_checks()
        config = dataclasses.replace(CONFIG, recheck_band_m=band)
        row = evaluate(job, PlanResult(Status.EXACT_SOLUTION, path), {}, config)
        assert row["valid"] is True and row["valid_simplified"] is True
        assert CORNER.scene.checks == checks


def test_an_integer_path_is_recorded_as_floats(tmp_path: Path) -> None:
    problem = parse_problem({"name": "whole", "arm": {"links": [1.0, 1.0, 1.0]},
                             "queries": [{"name": "q", "start": [0.0, 0.0, 0.0], "goal": [1.0, -1.0, 2.0]}]})
    row = run(problem, "q", preset(tmp_path, "IntegerPath"))
    assert row["path"] == [[0.0, 0.0, 0.0], [1.0, -1.0, 2.0]]
    assert all(type(x) is float for q in row["path"] for x in q)
    assert row["valid"] is True and row["path_length"] == pytest.approx(math.sqrt(6.0))


def test_the_simplification_is_seeded_by_the_job() -> None:
    """The simplifier draws random shortcuts: on an RRTConnect path of the paper query its result depends on the
    seed, and evaluate seeds it with the job's seed, so the row does not depend on what OMPL drew before."""
    from ompl import util as ou

    from fluidbench.bench.harness import seed_ompl

    rrtconnect = load_preset(ROOT / "planners" / "rrtconnect.toml")
    planner = rrtconnect.build()
    planner.setup(PAPER)
    query = PAPER.query("paper")
    seed_ompl(5)
    result = planner.solve(query, 1.0, 5)
    config = dataclasses.replace(CONFIG, simplify_time_s=5.0)  # converges well within: the limit never binds

    def simplified_length(seed: int, draws: int) -> float:
        seed_ompl(seed + 100)
        for _ in range(draws):  # RNGs created before grading take seeds from OMPL's seed generator
            ou.RNG().uniform01()
        return evaluate(Job(PAPER, query, rrtconnect, 0, seed), result, {}, config)["path_length_simplified"]

    assert simplified_length(1, 0) == simplified_length(1, 3) != simplified_length(2, 0)


def test_the_configured_simplifier_limit_and_seed_reach_the_shared_stage(tmp_path: Path, monkeypatch) -> None:
    """Every planner's path goes through the same simplification stage, with the suite's time limit (s) and the
    run's seed: a mutation of either would change results only when the limit cuts the loop short (machine speed),
    so the arguments are checked directly, and the stage's output is what the row reports."""
    from fluidbench.planning.ompl import space as ompl_space

    seen: list[tuple[float | None, int | None]] = []
    real = ompl_space.simplify_path

    def recording(problem, path, time_s=1.0, *, seed=None, si=None):
        seen.append((time_s, seed))
        return real(problem, path, time_s, seed=seed, si=si)

    monkeypatch.setattr(ompl_space, "simplify_path", recording)
    config = SuiteConfig(suite="grading", runs=1, budget_s=1.0, simplify_time_s=0.0375)
    row = execute(Job(PAPER, PAPER.query("paper"), load_preset(ROOT / "planners" / "rrtconnect_exact.toml"), 0, 5),
                  config)
    assert row["valid"] is True and seen == [(0.0375, 5)]
    assert row["path_length_simplified"] <= row["path_length"]
