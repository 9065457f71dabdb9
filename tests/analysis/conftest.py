"""Fixtures shared by the analysis tests."""

import pytest

from tests.analysis.episodes_data import run_small


@pytest.fixture(scope="session")
def dynamic_dir(tmp_path_factory):
    """A small real `fluidbench dynamic` folder (4 episodes, latency none), made once per test session."""
    return run_small(tmp_path_factory.mktemp("dynamic") / "out")
