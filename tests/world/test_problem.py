"""Tests for fluidbench.world.problem: the shipped problem files, random queries, and a corpus of bad files (docs/problems.md)."""

from __future__ import annotations

import hashlib
import math
from pathlib import Path

import numpy as np
import pytest

from fluidbench.world.problem import Bounds, Problem, ProblemError, Query, load_problem, load_problems, parse_problem
from fluidbench.world.scene import Box, Wall
from tests import ROOT

PROBLEMS = ROOT / "problems"
BAD = ROOT / "tests" / "bad_problems"
HALF_PI = math.pi / 2

ARM = '[arm]\nlinks = [1.0, 1.0, 1.0]\nwidth = 0.04\n'
WALLS = ('[[obstacles]]\ntype = "wall"\npoint = [1.25, 0.0]\nnormal = [-1.0, 0.0]\n'
         '[[obstacles]]\ntype = "wall"\npoint = [-1.25, 0.0]\nnormal = [1.0, 0.0]\n')
PAPER_Q = ('[[queries]]\nname = "paper"\nstart = [-1.5707963267948966, -1.5707963267948966, -1.5707963267948966]\n'
           'goal = [1.5707963267948966, 1.5707963267948966, 1.5707963267948966]\n')


def link_corners(q: np.ndarray, links=(1.0, 1.0, 1.0), width: float = 0.04) -> np.ndarray:
    """Corners of each link rectangle (length l along the segment, width across), m: shape (dof, 4, 2).

    Independent of fluidbench.world.arm / FCL: plain trigonometry on absolute angles.
    """
    q = np.asarray(q, dtype=float)
    d = np.stack([np.cos(q), np.sin(q)], axis=-1)
    joints = np.vstack([[0.0, 0.0], np.cumsum(d * np.asarray(links)[:, None], axis=0)])
    perp = np.stack([-d[:, 1], d[:, 0]], axis=-1) * width / 2
    a, b = joints[:-1], joints[1:]
    return np.stack([a + perp, a - perp, b + perp, b - perp], axis=1)


def clear_of_paper_walls(q: np.ndarray) -> bool:
    """Truth for the paper scene: every link rectangle lies strictly inside -1.25 < x < 1.25."""
    return bool(np.all(np.abs(link_corners(q)[..., 0]) < 1.25))


def write(tmp_path: Path, text: str, name: str = "p.toml") -> Path:
    p = tmp_path / name
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(text, encoding="utf-8")
    return p


# --- the shipped problem files ----------------------------------------------------------------------------------


def test_paper_walls_values():
    p = load_problem(PROBLEMS / "paper_walls.toml")
    assert isinstance(p, Problem)
    assert p.name == "paper_walls" and p.family == "paper"
    assert p.arm.links == (1.0, 1.0, 1.0) and p.arm.width == 0.04 and p.dof == 3
    assert p.resolution_rad == 0.01
    assert p.source == PROBLEMS / "paper_walls.toml"
    assert len(p.obstacles) == 2 and all(isinstance(o, Wall) for o in p.obstacles)
    assert tuple(p.obstacles[0].point) == (1.25, 0.0) and tuple(p.obstacles[0].normal) == (-1.0, 0.0)
    assert tuple(p.obstacles[1].point) == (-1.25, 0.0) and tuple(p.obstacles[1].normal) == (1.0, 0.0)
    np.testing.assert_array_equal(p.bounds.lower, [-math.pi] * 3)
    np.testing.assert_array_equal(p.bounds.upper, [math.pi] * 3)
    assert p.bounds.wrap == (False, False, False)
    names = [q.name for q in p.queries]
    assert names == ["paper", "alt_goal"]
    paper = p.query("paper")
    np.testing.assert_array_equal(paper.start, [-HALF_PI] * 3)
    np.testing.assert_array_equal(paper.goal, [HALF_PI] * 3)
    assert paper.solvable is None
    alt = p.query("alt_goal")
    np.testing.assert_array_equal(alt.start, [-HALF_PI] * 3)
    np.testing.assert_array_equal(alt.goal, [3 * math.pi / 4, math.pi / 4, HALF_PI])
    np.testing.assert_allclose(p.arm.end_effector(alt.goal), [0.0, 1.0 + math.sqrt(2)], atol=1e-12)  # Fig. 11, ours
    for q in (paper.start, paper.goal, alt.goal):
        assert clear_of_paper_walls(q) and p.scene.is_valid(q)
    # the straight-out arm crosses the wall at x = 1.25: the scene must see the walls
    assert not clear_of_paper_walls(np.zeros(3)) and not p.scene.is_valid(np.zeros(3))
    with pytest.raises(KeyError, match="no query 'nope'"):
        p.query("nope")


def test_loading_does_not_count_checks():
    p = load_problem(PROBLEMS / "paper_walls.toml")
    assert p.scene.checks == 0


def test_free_space_values():
    p = load_problem(PROBLEMS / "free_space.toml")
    assert p.name == "free_space" and p.family == "paper"
    assert p.arm.links == (1.0, 1.0, 1.0) and p.arm.width == 0.04
    assert p.obstacles == ()
    assert [q.name for q in p.queries] == ["paper"]
    np.testing.assert_array_equal(p.query("paper").start, [-HALF_PI] * 3)
    np.testing.assert_array_equal(p.query("paper").goal, [HALF_PI] * 3)
    assert p.scene.is_valid(np.zeros(3))  # nothing to hit


def test_load_problems_directory_sorted_and_recursive(tmp_path):
    probs = load_problems([PROBLEMS])
    names = [p.name for p in probs]
    assert {"paper_walls", "free_space"} <= set(names)
    files = [p.source for p in probs]
    assert files == sorted(files)
    write(tmp_path, f'name = "b"\n{ARM}{PAPER_Q}', "z/deep/b.toml")
    write(tmp_path, f'name = "a"\n{ARM}{PAPER_Q}', "a.toml")
    got = load_problems([tmp_path])
    assert [p.name for p in got] == ["a", "b"]
    assert got[1].family == "deep"  # default family: the parent folder's name
    assert [p.name for p in load_problems(tmp_path / "a.toml")] == ["a"]  # a single path is accepted too


def test_load_problems_rejects_duplicate_names(tmp_path):
    a = write(tmp_path, f'name = "same"\n{ARM}{PAPER_Q}', "one/a.toml")
    b = write(tmp_path, f'name = "same"\n{ARM}{PAPER_Q}', "two/b.toml")
    with pytest.raises(ProblemError) as e:
        load_problems([tmp_path])
    msg = str(e.value)
    assert msg.startswith(f"{b}: name: duplicate problem name 'same'") and str(a) in msg


def test_same_file_twice_is_not_a_duplicate(tmp_path):
    a = write(tmp_path, f'name = "a"\n{ARM}{PAPER_Q}')
    assert len(load_problems([a, tmp_path])) == 1


def test_defaults_and_optional_fields(tmp_path):
    text = ('name = "opt"\ndescription = "d"\nresolution_rad = 0.005\n'
            '[arm]\nlinks = [1, 2]\n'  # TOML integers are numbers; width defaults
            '[bounds]\nlower = [-3.141592653589793, -2.0]\nupper = [3.141592653589793, 2.0]\nwrap = [true, false]\n'
            '[[obstacles]]\ntype = "box"\ncenter = [0.0, 0.25]\nsize = [0.6, 0.1]\n'  # yaw 0: base outside
            '[[queries]]\nname = "q"\nstart = [-1.0, -1.0]\ngoal = [-2.0, -1.5]\nsolvable = true\n')
    p = load_problem(write(tmp_path, text, "fam/opt.toml"))
    assert p.family == "fam" and p.description == "d" and p.resolution_rad == 0.005
    assert p.arm.links == (1.0, 2.0) and p.arm.width == 0.04
    assert p.bounds.wrap == (True, False)
    np.testing.assert_array_equal(p.bounds.lower, [-math.pi, -2.0])
    assert isinstance(p.obstacles[0], Box) and p.obstacles[0].yaw == 0.0
    assert p.query("q").solvable is True


def test_bom_is_tolerated(tmp_path):
    p = tmp_path / "bom.toml"
    p.write_bytes(b"\xef\xbb\xbf" + f'name = "bom"\n{ARM}{PAPER_Q}'.encode())
    assert load_problem(p).name == "bom"


def test_parse_problem_from_a_table():
    import tomllib

    p = parse_problem(tomllib.loads(f'name = "t"\n{ARM}{WALLS}{PAPER_Q}'), source="<memory>", family="gen")
    assert p.family == "gen" and p.source is None and len(p.obstacles) == 2
    with pytest.raises(ProblemError, match=r"^<memory>: arm: missing required field$"):
        parse_problem({"name": "t"}, source="<memory>")


def test_query_and_bounds_are_frozen_values():
    q = Query("a", [0.0, 1.0], [1.0, 2.0])
    assert q == Query("a", np.array([0.0, 1.0]), np.array([1.0, 2.0])) and hash(q) == hash(Query("a", [0, 1], [1, 2]))
    with pytest.raises(ValueError):
        q.start[0] = 5.0  # read-only array
    with pytest.raises(AttributeError):
        q.name = "b"  # type: ignore[misc]
    b = Bounds([-1.0, -1.0], [1.0, 1.0], (False, True))
    assert b.contains([0.0, 1.0]) and not b.contains([0.0, 1.1]) and b.dof == 2
    with pytest.raises(ValueError):
        Bounds([-1.0], [1.0, 1.0], (False,))


# --- random queries ---------------------------------------------------------------------------------------------


def _random_problem(tmp_path: Path, seed: int, count: int = 20) -> Problem:
    text = f'name = "r{seed}"\n{ARM}{WALLS}[random_queries]\ncount = {count}\nseed = {seed}\n'
    return load_problem(write(tmp_path, text, f"r{seed}_{count}.toml"))


def test_random_queries_valid_in_bounds_and_named(tmp_path):
    p = _random_problem(tmp_path, seed=7)
    assert [q.name for q in p.queries] == [f"random-{i:03d}" for i in range(20)]
    for q in p.queries:
        for s in (q.start, q.goal):
            assert p.bounds.contains(s)
            assert clear_of_paper_walls(s)  # independent geometry, not FCL
        assert q.solvable is None


def test_random_queries_follow_the_documented_rejection_procedure(tmp_path):
    """Replicate the contract: default_rng(seed), uniform in the bounds, start then goal, reject invalid draws."""
    p = _random_problem(tmp_path, seed=7, count=10)
    rng = np.random.default_rng(7)
    lo, hi = np.full(3, -math.pi), np.full(3, math.pi)

    def draw():
        while True:
            q = rng.uniform(lo, hi)
            if clear_of_paper_walls(q):
                return q

    for q in p.queries:
        np.testing.assert_array_equal(q.start, draw())
        np.testing.assert_array_equal(q.goal, draw())


def test_random_queries_deterministic_and_seed_dependent(tmp_path):
    a = _random_problem(tmp_path, seed=7).queries
    b = _random_problem(tmp_path / "again", seed=7).queries
    c = _random_problem(tmp_path, seed=8).queries
    assert a == b
    assert all(not np.array_equal(x.start, y.start) for x, y in zip(a, c))
    # the shipped file's random queries are these same draws (same arm, walls, bounds and seed)
    shipped = [q for q in load_problem(PROBLEMS / "paper_walls_random.toml").queries][:20]
    assert tuple(shipped) == a


def test_random_names_widen_past_999(tmp_path):
    text = f'name = "many"\n{ARM}[random_queries]\ncount = 1001\nseed = 1\n'
    p = load_problem(write(tmp_path, text))
    assert p.queries[0].name == "random-0000" and p.queries[-1].name == "random-1000"


# --- the corpus of bad files ------------------------------------------------------------------------------------

BAD_CASES = {
    "syntax_error": "toml: invalid TOML syntax: ",
    "encoding": "encoding: not valid UTF-8: byte 0xe9 at line 3",
    "missing_name": "name: missing required field",
    "empty_name": "name: must not be empty",
    "missing_arm": "arm: missing required field",
    "unknown_top_field": "colour: unknown field",
    "unknown_arm_field": "arm.lenghts: unknown field",
    "unknown_obstacle_field": "obstacles[0].thickness: unknown field",
    "unknown_obstacle_type": "obstacles[0].type: unknown obstacle type 'cone'",
    "missing_obstacle_type": "obstacles[0].type: missing required field",
    "unknown_query_field": "queries[0].goals: unknown field",
    "unknown_bounds_field": "bounds.wrapped: unknown field",
    "unknown_random_field": "random_queries.number: unknown field",
    "bool_link_length": "arm.links[1]: expected a number, got a boolean (true)",
    "string_links": "arm.links: expected an array of link lengths, got a string",
    "date_width": "arm.width: expected a number, got a date",
    "one_link": "arm.links: an arm needs 2 or more links, got 1",
    "zero_link_length": "arm.links[1]: must be > 0, got 0.0",
    "negative_width": "arm.width: must be > 0, got -0.04",
    "nan_link": "arm.links[1]: not a finite number (nan)",
    "inf_goal": "queries[0].goal[2]: not a finite number (inf)",
    "nan_yaw": "obstacles[0].yaw: not a finite number (nan)",
    "nan_bounds": "bounds.lower[1]: not a finite number (nan)",
    "zero_resolution": "resolution_rad: must be > 0",
    "start_arity": "queries[0].start: expected 3 numbers (one per link), got 2",
    "normal_arity": "obstacles[0].normal: expected 2 numbers",
    "bounds_arity": "bounds.upper: expected 3 numbers (one per link), got 2",
    "zero_normal": "obstacles[0].normal: zero normal",
    "zero_box_size": "obstacles[0].size[1]: must be > 0",
    "obstacles_not_array": "obstacles: expected an array of tables ([[obstacles]]), got a table",
    "inverted_bounds": "bounds.lower[1]: inverted bounds: lower 2.0 >= upper 1.0",
    "wrap_type": "bounds.wrap[0]: expected a boolean, got a string",
    "wrap_arity": "bounds.wrap: expected 3 booleans",
    "wrap_span": "bounds.wrap[0]: a wrapped (continuous) joint needs upper - lower = 2 pi, got 2.0",
    "start_outside_bounds": "queries[0].start[0]: 3.5 rad is outside the bounds",
    "goal_in_collision": "queries[0].goal: in collision",
    "start_in_box": "queries[0].start: in collision",
    "base_behind_wall": "obstacles[0]: the base (origin) is on the obstacle side of the wall",
    "base_on_wall_line": "obstacles[0]: the base (origin) is on the obstacle side of the wall or on its line (offset k = -n.point = 0 m",
    "base_inside_box": "obstacles[0]: the base (origin) is inside or on the box",
    "base_inside_rotated_box": "obstacles[0]: the base (origin) is inside or on the box",
    "duplicate_query_names": "queries[1].name: duplicate query name 'a' (also queries[0])",
    "random_name_clash": "queries[0].name: duplicate query name 'random-001' (also generated by [random_queries])",
    "no_queries": "queries: no queries",
    "random_count_zero": "random_queries.count: must be >= 1, got 0",
    "random_count_float": "random_queries.count: expected an integer, got a float",
    "random_missing_seed": "random_queries.seed: missing required field",
    "random_negative_seed": "random_queries.seed: must be >= 0, got -1",
    "random_impossible": "random_queries: no valid start found in 10000 uniform draws",
    "solvable_type": "queries[0].solvable: expected a boolean, got a string",
    # witnesses and tiers (docs/problems.md "Witnesses and tiers")
    "witness_collides": "queries[0].witness: collides with an obstacle on segment 0 (waypoints 0 -> 1) at the strict "
                        "resolution 0.001 rad",
    "witness_clips_box": "queries[0].witness: collides with an obstacle on segment 0",
    "witness_wrong_start": "queries[0].witness: does not start at the start (off by 0.1 rad)",
    "witness_wrong_end": "queries[0].witness: does not end at the goal (off by 0.1 rad)",
    "witness_arity": "queries[0].witness[1]: expected 3 numbers (one per link), got 2",
    "witness_one_state": "queries[0].witness: expected an array of 2 or more states (a path from start to goal), got 1 "
                         "state",
    "witness_outside_bounds": "queries[0].witness[1][2]: -3.5 rad is outside the bounds",
    "witness_unsolvable": "queries[0].witness: a witness proves the query solvable, but solvable = false",
    "tier_unknown": "queries[0].tier: unknown tier 'extreme' (expected 'trivial', 'easy', 'medium', 'hard')",
    "tier_without_witness": "queries[0].tier: a tier needs the witness it is computed from",
    "tier_wrong": "queries[0].tier: 'easy' does not follow from the witness: the rule gives 'trivial'",
    # moving obstacles (docs/dynamic.md "Moving obstacles")
    "motion_unknown_type": "obstacles[0].motion.type: unknown motion type 'spin' (expected 'linear', 'oscillate', "
                           "'waypoints')",
    "motion_missing_velocity": "obstacles[0].motion.velocity: missing required field",
    "motion_extra_field": "obstacles[0].motion.period: unknown field (allowed: type, velocity, yaw_rate)",
    "motion_velocity_arity": "obstacles[0].motion.velocity: expected 2 numbers (vx, vy in m/s), got 3",
    "motion_nan_yaw_rate": "obstacles[0].motion.yaw_rate: not a finite number (nan)",
    "motion_zero_period": "obstacles[0].motion.period: must be > 0, got 0.0",
    "motion_zero_axis": "obstacles[0].motion.axis: zero axis",
    "motion_times_not_increasing": "obstacles[0].motion.times[2]: times must be strictly increasing (2.0 then 2.0)",
    "motion_times_not_from_zero": "obstacles[0].motion.times[0]: the first time must be 0, got 1.0",
    "motion_first_point_mismatch": "obstacles[0].motion.points[0]: must equal the obstacle's declared position "
                                   "[2.0, 1.0], got [2.1, 1.0]",
    "motion_points_arity": "obstacles[0].motion.points: expected 3 points (one per time), got 2",
    "motion_covers_base": "obstacles[0].motion: the obstacle covers the base (origin) at t = 9.2",
    "motion_not_table": "obstacles[0].motion: expected a table, got a string",
    "motion_start_hit_at_t0": "queries[0].start: in collision",
    "dynamics_zero_period": "dynamics.period: must be > 0, got 0.0",
    "dynamics_unknown_field": "dynamics.rate: unknown field (allowed: period, max_joint_speed, horizon, goal_tolerance)",
    # disks and polygons (docs/problems.md "Obstacles")
    "polygon_self_intersecting": "obstacles[0].vertices: edges 0 (vertices 0-1) and 2 (vertices 2-3) meet: the polygon "
                                 "is not simple (self-intersecting)",
    "polygon_two_vertices": "obstacles[0].vertices: expected an array of 3 or more [x, y] points (m), got 2",
    "polygon_collinear": "obstacles[0].vertices: collinear vertices only (the polygon has no area)",
    "polygon_repeated_vertex": "obstacles[0].vertices[3]: repeated vertex: equals vertices[1] [2.0, 1.0]",
    "polygon_covers_base": "obstacles[0]: the base (origin) is inside or on the polygon",
    "polygon_vertex_arity": "obstacles[0].vertices[1]: expected 2 numbers (x, y in m), got 3",
    "disk_zero_radius": "obstacles[0].radius: must be > 0, got 0.0",
    "disk_negative_radius": "obstacles[0].radius: must be > 0, got -0.2",
    "disk_covers_base": "obstacles[0]: the base (origin) is inside or on the disk",
    "start_hits_disk": "queries[0].start: in collision (the arm touches obstacles[1] (disk))",
    "start_hits_polygon": "queries[0].start: in collision (the arm touches obstacles[0] (polygon))",
}


def test_corpus_is_complete_and_distinct():
    files = sorted(BAD.glob("*.toml"))
    assert {f.stem for f in files} == set(BAD_CASES)
    assert len(files) >= 20
    assert len({hashlib.sha256(f.read_bytes()).hexdigest() for f in files}) == len(files)


@pytest.mark.parametrize("stem", sorted(BAD_CASES))
def test_bad_file(stem):
    path = BAD / f"{stem}.toml"
    with pytest.raises(ProblemError) as e:
        load_problem(path)
    err = e.value
    msg = str(err)
    assert msg.startswith(f"{path}: "), msg
    assert "\n" not in msg and "\r" not in msg
    assert msg == f"{err.file}: {err.field}: {err.reason}"
    assert BAD_CASES[stem] in msg, msg
    assert isinstance(err, ValueError)


def test_bad_file_also_fails_load_problems():
    with pytest.raises(ProblemError, match="goal_in_collision.toml: queries"):
        load_problems([BAD / "goal_in_collision.toml"])


def test_syntax_error_has_line_info():
    msg = str(pytest.raises(ProblemError, load_problem, BAD / "syntax_error.toml").value)
    assert "line 3" in msg


def test_missing_file_and_empty_directory(tmp_path):
    with pytest.raises(ProblemError, match=r"nope\.toml: file: no such file$"):
        load_problem(tmp_path / "nope.toml")
    with pytest.raises(ProblemError, match=r"file: directory holds no \*\.toml problem files$"):
        load_problems([tmp_path])
