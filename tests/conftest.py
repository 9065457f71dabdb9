"""Fixtures shared by the whole test tree, and the ``slow`` marker (docs/design.md, "Layout": testing).

``python -m pytest -m "not slow"`` leaves out the tests marked here: whole suites through real worker servers,
figures and animations, served pages, and the few single tests that take seconds each (``--durations`` of a full
run); ``make test`` (plain ``python -m pytest``) still runs every test."""

from collections.abc import Sequence
from pathlib import Path

import pytest

from fluidbench.world.problem import load_problem
from tests import ROOT

SLOW_FILES = (
    "tests/analysis/test_animate.py",
    "tests/analysis/test_arena.py",
    "tests/analysis/test_episode_plots.py",
    "tests/analysis/test_plots.py",
    "tests/bench/test_dynamic.py",
    "tests/bench/test_episodes.py",
    "tests/bench/test_executor.py",
    "tests/bench/test_store.py",
    "tests/studies/test_families.py",
    "tests/studies/test_overhead.py",
    "tests/studies/test_paper.py",
)
"""Test files that are slow as a whole: real suites, episodes, figures or servers in most of their tests."""

SLOW_TESTS = (
    "tests/analysis/test_claims.py::test_compare_verdicts_and_the_cli",
    "tests/analysis/test_claims_roles.py::test_a_user_planner_with_role_subject_gets_claims_rows_from_real_runs",
    "tests/analysis/test_export.py::test_planner_arena_loads_the_database",
    "tests/bench/test_harness.py::test_same_command_twice_gives_the_same_table",
    "tests/planning/fluid/test_flow.py::test_no_normal_velocity_on_the_ball",
    "tests/planning/fluid/test_maps.py::test_exact_map_sends_the_sphere_onto_the_wall_set_boundary",
    "tests/planning/fluid/test_maps.py::test_round_trips_and_jacobian",
    "tests/planning/fluid/test_nd_flow.py::test_no_normal_flux_on_the_sphere",
    "tests/planning/fluid/test_raycast.py::test_every_fcl_collision_is_inside_a_model",
    "tests/planning/fluid/test_raycast.py::test_models_swallow_little_free_space",
    "tests/planning/fluid/test_raycast.py::test_ray_rho_is_the_first_exit_and_its_gradient_matches_finite_differences",
    "tests/planning/fluid/test_synthesis.py::test_a_wall_whose_set_wraps_around_is_synthesised",
    "tests/planning/fluid/test_synthesis.py::test_star_table_rho_matches_numpy_envelope",
    "tests/planning/fluid/test_tables.py::test_the_tabulated_radius_is_within_its_proved_bound",
    "tests/planning/test_contract.py::test_the_dynamic_runner_refuses_a_planner_without_the_reactive_ability",
    "tests/studies/test_resolution.py::test_resolution_study",
    "tests/studies/test_scaling.py::test_run_scaling_writes_table_and_plot",
    "tests/test_cli.py::test_list_groups_problems_by_family",
    "tests/test_cli.py::test_plot_options_choose_the_files",
    "tests/test_readme.py::test_the_claims_table_is_generated_from_the_committed_folders",
    "tests/world/test_exact_checker.py::test_exact_state_check_matches_fcl_and_geometry",
    "tests/world/test_problem.py::test_load_problems_directory_sorted_and_recursive",
    "tests/world/test_shapes.py::test_exact_checker_matches_fcl_and_geometry_on_disks_and_polygons",
)
"""Single slow tests (every parametrization of each) in otherwise fast files."""

SLOW_FIXTURES = ("dynamic_dir", "dynamic_folder")
"""Fixtures that make a real result folder (here and in tests/analysis/conftest.py): every test using one is slow."""


def is_slow(nodeid: str, fixtures: tuple[str, ...] | list[str] = ()) -> bool:
    """Whether the test ``nodeid`` (rootdir-relative, parametrization included) is in the slow lists."""
    test = nodeid.partition("[")[0]
    return (test.partition("::")[0] in SLOW_FILES or test in SLOW_TESTS
            or any(f in SLOW_FIXTURES for f in fixtures))


def pytest_collection_modifyitems(config, items):
    for item in items:
        if is_slow(item.nodeid, getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.slow)


@pytest.fixture(scope="module")
def walls():
    """problems/paper_walls.toml, the paper's scene (one load per test module, as each module had its own)."""
    return load_problem(ROOT / "problems" / "paper_walls.toml")


def moving_scene(obstacles: str, horizon: float, start: Sequence[float], goal: Sequence[float],
                 name: str = "tiny_moving", query: str = "q", family: str = "dynamic-test") -> str:
    """The TOML of a moving scene of a test's own: the paper's arm (three 1 m links), ``obstacles`` (their
    [[obstacles]] tables, motions included), [dynamics] horizon (s) and one query from start to goal (rad)."""
    return (f'name = "{name}"\nfamily = "{family}"\n[arm]\nlinks = [1.0, 1.0, 1.0]\n{obstacles.strip()}\n'
            f'[dynamics]\nhorizon = {horizon}\n[[queries]]\nname = "{query}"\nstart = {list(start)}\n'
            f'goal = {list(goal)}\n')


@pytest.fixture(scope="session")
def dynamic_folder(tmp_path_factory):
    """`fluidbench dynamic` on a scene of the test's own: ``dynamic_folder(scene, *flags)`` writes the scene (TOML
    text, :func:`moving_scene`) into a fresh folder, runs the command with ``--problems SCENE *flags --out OUT``,
    asserts exit 0 and returns (the scene file, OUT, the command's arguments)."""
    from fluidbench.cli import main

    def run(scene: str, *flags: str) -> tuple[Path, Path, list[str]]:
        root = tmp_path_factory.mktemp("dynamic")
        path = root / "scene.toml"
        path.write_text(scene)
        args = ["dynamic", "--problems", str(path), *flags, "--out", str(root / "out")]
        assert main(args) == 0
        return path, root / "out", args

    return run
