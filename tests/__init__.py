"""The tests mirror the package: tests/world, tests/planning, tests/bench, tests/analysis, tests/studies; the
whole-command and documentation tests stand at the top."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
"""The project root (problems/, planners/, docs/ live there)."""
