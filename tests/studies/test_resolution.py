"""fluidbench.studies.resolution: OMPL presets at several motion resolutions, graded by the same strict re-check."""

from __future__ import annotations

import pandas as pd
import pytest

from fluidbench.bench.jobs import SuiteConfig
from fluidbench.cli import main
from fluidbench.planning.registry import resolve_presets
from fluidbench.studies.resolution import resolution_table, run_resolution
from fluidbench.world.problem import load_problems
from tests import ROOT


def test_resolution_study(tmp_path):
    problems = load_problems([ROOT / "problems" / "paper_walls.toml"])
    presets = resolve_presets(["rrtconnect_exact"])
    config = SuiteConfig(runs=2, budget_s=1.0, simplify_time_s=0.05, suite="resolution")
    table = run_resolution(tmp_path, problems, presets, (0.01, "ompl"), config)
    assert list(table["preset"]) == ["rrtconnect_exact@0.01", "rrtconnect_exact@ompl"]
    assert table["resolution_rad"].tolist() == pytest.approx([0.01, 0.1088], abs=1e-4)
    assert (table["runs"] == 4).all() and table["strongest"].sum() == 1
    runs = pd.read_parquet(tmp_path / "runs.parquet")
    assert set(runs["strict_resolution_rad"]) == {0.001}  # every configuration is judged at the problem's
    assert (tmp_path / "resolution.md").read_text().startswith("# Motion resolution")
    best = table[table["strongest"]].iloc[0]
    assert best["valid_rate"] == table["valid_rate"].max()


def test_resolution_table_prefers_valid_over_fast():
    rows = []
    for preset, res, valid, time_s in (("a@0.01", 0.01, True, 0.002), ("a@ompl", 0.1, False, 0.0005)):
        for run in range(4):
            rows.append({"preset": preset, "planner": "og.RRTConnect", "checker": "exact", "resolution_rad": res,
                         "solved": True, "valid": valid or run > 0, "time_s": time_s, "checks": 10, "solvable": True})
    frame = pd.DataFrame(rows)
    for col in ("solved", "valid", "solvable"):
        frame[col] = frame[col].astype("boolean")
    table = resolution_table(frame).set_index("preset")
    assert table.loc["a@ompl", "valid_rate"] == 0.75 and table.loc["a@0.01", "strongest"]
    assert not table.loc["a@ompl", "strongest"]


def test_resolution_cli_rejects_an_impl_preset_without_a_resolution(tmp_path, capsys):
    plain = tmp_path / "plain.toml"
    plain.write_text('impl = "tests.faulty_planners:Straight"\n', encoding="utf-8")
    assert main(["resolution", "--planners", str(plain), "--runs", "1", "--out", str(tmp_path / "r")]) == 2
    assert "resolution_rad" in capsys.readouterr().err
