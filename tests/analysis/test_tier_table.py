"""fluidbench.analysis.tier_table: valid share and median time of valid runs per preset and difficulty tier."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from fluidbench.analysis.tier_table import render_tier_table, tier_table


def _runs(rows: list[tuple[str, str, str | None, str, bool, float]]) -> pd.DataFrame:
    return pd.DataFrame(rows, columns=["family", "preset", "tier", "status", "valid", "time_s"])


RUNS = _runs([
    ("walls", "a", "easy", "EXACT_SOLUTION", True, 0.001),
    ("walls", "a", "easy", "EXACT_SOLUTION", True, 0.003),
    ("walls", "a", "easy", "EXACT_SOLUTION", False, 0.0001),  # solved but rejected by the strict re-check
    ("walls", "a", "hard", "TIMEOUT", False, 1.0),
    ("boxes", "a", "hard", "EXACT_SOLUTION", True, 0.010),
    ("walls", "b", "easy", "APPROXIMATE_SOLUTION", False, 0.00001),  # gives up at once: no time
    ("walls", "b", "easy", "EXACT_SOLUTION", True, 0.002),
    ("walls", "b", "easy", "EXACT_SOLUTION", True, 0.004),
    ("walls", "b", "hard", "EXACT_SOLUTION", True, 0.020),
    ("boxes", "b", "hard", "EXACT_SOLUTION", True, 0.030),
    ("walls", "a", None, "INFEASIBLE", False, 0.0),  # an unsolvable query: no tier, left out
])


def test_pooled_rows_count_valid_runs_and_time_only_valid_ones():
    table = tier_table(RUNS).set_index("preset")
    assert list(table.index) == ["a", "b"]
    assert table.loc["a", "easy_runs"] == 3 and table.loc["a", "hard_runs"] == 2
    assert table.loc["a", "easy_valid"] == pytest.approx(2 / 3)
    assert table.loc["a", "easy_time_ms"] == pytest.approx(2.0)  # median of 1 and 3 ms; the rejected 0.1 ms is out
    assert table.loc["a", "hard_valid"] == pytest.approx(0.5)
    assert table.loc["a", "hard_time_ms"] == pytest.approx(10.0)  # the timed-out run has no time
    assert table.loc["b", "easy_time_ms"] == pytest.approx(3.0)  # the fail-fast run never lowers the median
    assert table.loc["b", "hard_time_ms"] == pytest.approx(25.0)
    assert "medium_runs" not in table.columns  # no run has that tier
    assert "trivial_runs" not in table.columns


def test_per_family_rows():
    table = tier_table(RUNS, by_family=True)
    assert list(zip(table["family"], table["preset"])) == [("boxes", "a"), ("boxes", "b"), ("walls", "a"),
                                                            ("walls", "b")]
    boxes_a = table.iloc[0]
    assert boxes_a["easy_runs"] == 0 and np.isnan(boxes_a["easy_valid"]) and np.isnan(boxes_a["easy_time_ms"])
    assert boxes_a["hard_valid"] == 1.0 and boxes_a["hard_time_ms"] == pytest.approx(10.0)


def test_a_tier_without_a_valid_run_shows_no_time():
    runs = _runs([("walls", "straight", "easy", "INFEASIBLE", False, 0.00002),
                  ("walls", "straight", "easy", "INFEASIBLE", False, 0.00003)])
    table = tier_table(runs)
    assert table.loc[0, "easy_valid"] == 0.0 and np.isnan(table.loc[0, "easy_time_ms"])
    assert render_tier_table(table).splitlines()[-1] == "| `straight` | 0 % · - |"


def test_rendered_cells_and_headers():
    text = render_tier_table(tier_table(RUNS)).splitlines()
    assert text[0] == "| preset | easy (n = 3) | hard (n = 2) |"
    assert text[1] == "|:--|--:|--:|"
    assert text[2] == "| `a` | 67 % · 2 ms | 50 % · 10 ms |"
    assert text[3] == "| `b` | 67 % · 3 ms | 100 % · 25 ms |"
    per_family = render_tier_table(tier_table(RUNS, by_family=True)).splitlines()
    assert per_family[0] == "| family | preset | easy | hard (n = 1) |"  # easy: the counts differ between rows
    assert per_family[2] == "| boxes | `a` |  | 100 % · 10 ms |"  # no run of that tier: an empty cell


def test_bad_tables_are_named():
    with pytest.raises(ValueError, match="no tier column"):
        tier_table(RUNS.drop(columns="tier"))
    with pytest.raises(ValueError, match="no family column"):
        tier_table(RUNS.drop(columns="family"), by_family=True)
    with pytest.raises(ValueError, match="label the problems"):
        tier_table(RUNS.assign(tier=None))


def test_a_links_table_has_a_column_per_arm_size_fewest_first():
    from fluidbench.analysis.tier_table import links_table, render_level_table

    runs = RUNS.assign(dof=[7, 7, 7, 2, 2, 7, 7, 7, 2, 2, None])  # the unsolvable query's run has no arm size here
    table = links_table(runs)
    assert table.attrs["levels"] == [2, 7]
    assert table.set_index("preset").loc["a", "2_time_ms"] == pytest.approx(10.0)  # 1 s timeout: no time
    text = render_level_table(table, label=lambda n: f"{n} links").splitlines()
    assert text[0] == "| preset | 2 links (n = 2) | 7 links (n = 3) |"
    assert text[2] == "| `a` | 50 % · 10 ms | 67 % · 2 ms |"
    with pytest.raises(ValueError, match="no dof column"):
        links_table(RUNS)
