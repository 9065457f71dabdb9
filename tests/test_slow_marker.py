"""The slow lists of tests/conftest.py name tests that exist (a renamed test would silently leave the fast subset)."""

import ast

from tests import ROOT
from tests.conftest import SLOW_FILES, SLOW_TESTS, is_slow


def test_every_slow_file_and_test_exists():
    for path in SLOW_FILES:
        assert (ROOT / path).is_file(), path
    for nodeid in SLOW_TESTS:
        path, _, name = nodeid.partition("::")
        tree = ast.parse((ROOT / path).read_text(encoding="utf-8"))
        assert name in {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}, nodeid


def test_is_slow_matches_files_tests_parametrizations_and_fixtures():
    assert is_slow("tests/bench/test_executor.py::test_jobs_2_gives_the_same_table")
    assert is_slow("tests/planning/fluid/test_maps.py::test_round_trips_and_jacobian[exact2]")
    assert not is_slow("tests/planning/fluid/test_maps.py::test_round_trips_and_jacobian_other")
    assert not is_slow("tests/analysis/test_claims.py::test_compare")
    assert is_slow("tests/analysis/test_episode_report.py::test_x", ["tmp_path", "dynamic_dir"])
