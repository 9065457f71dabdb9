"""fluidbench.studies.speed: the interleaved speed ratios (paired bootstrap of a ratio of medians, the strongest baseline,
setup counted, machine load recorded)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from fluidbench.cli import main
from fluidbench.studies.speed import ratio_interval, render, speed_bench, write_bench


def test_ratio_interval_of_known_ratios():
    rng = np.random.default_rng(3)
    mine = rng.uniform(1.0, 2.0, size=40)
    point, lo, hi = ratio_interval(3.0 * mine, mine)
    assert (point, lo, hi) == pytest.approx((3.0, 3.0, 3.0))  # paired: every resample keeps the exact ratio
    base = rng.uniform(4.0, 6.0, size=40)
    point, lo, hi = ratio_interval(base, mine)
    assert point == pytest.approx(np.median(base) / np.median(mine)) and lo < point < hi
    with_gaps = base.copy()
    with_gaps[:5] = np.nan  # runs that were not valid are dropped inside each resample
    assert ratio_interval(with_gaps, mine)[0] == pytest.approx(np.median(base[5:]) / np.median(mine))
    assert ratio_interval(base, mine, seed=1) == ratio_interval(base, mine, seed=1)


def test_speed_bench_interleaves_and_names_the_strongest_baseline(tmp_path):
    result = speed_bench(presets=("rrtconnect", "rrtconnect_exact@ompl"), runs=4, n_boot=200)
    runs = result.runs
    assert len(runs) == 3 * 4 and set(runs["preset"]) == {"fluid", "rrtconnect", "rrtconnect_exact@ompl"}
    first, second = (list(runs[runs["round"] == r]["preset"]) for r in (0, 1))
    assert first == ["fluid", "rrtconnect", "rrtconnect_exact@ompl"] and second == first[::-1]  # A B C, C B A
    assert runs["valid"].all() and list(runs["seed"].unique()) == [1, 2, 3, 4]
    fcl = runs[runs["preset"] == "rrtconnect"]["checks"].to_numpy()
    coarse = runs[runs["preset"] == "rrtconnect_exact@ompl"]["checks"].to_numpy()
    assert np.all(coarse < fcl)
    presets = result.presets.set_index("preset")
    assert presets.loc["rrtconnect_exact@ompl", "checker"] == "exact" and (presets["setup_s"] > 0).all()
    mine = runs[runs["preset"] == "fluid"]
    assert presets.loc["fluid", "time_us_median"] == pytest.approx(1e6 * mine["time_s"].median())  # all 4 valid
    assert presets.loc["fluid", "to_valid_us_median"] == pytest.approx(presets.loc["fluid", "time_us_median"])
    ratios = result.ratios
    assert set(ratios["setup"]) == {"none", "setup_s / 10", "setup_s / 1"}
    assert ratios["strongest"].sum() == 3 and result.meta["strongest_baseline"] in ("rrtconnect",
                                                                                     "rrtconnect_exact@ompl")
    assert np.all((ratios["ratio_lo"] <= ratios["ratio"]) & (ratios["ratio"] <= ratios["ratio_hi"]))
    meta = result.meta
    assert meta["cpu"] and len(meta["load_average_before"]) == 3 and meta["load_average_after"] is not None
    text = render(result)
    assert "strongest baseline:" in text and "load average" in text
    write_bench(tmp_path, result)
    assert json.loads((tmp_path / "meta.json").read_text())["runs"] == 4
    assert {p.name for p in tmp_path.iterdir()} == {"runs.csv", "speed.csv", "ratios.csv", "meta.json", "floor.csv"}
    floor = result.floor.set_index("preset")  # the exact-checker baseline's time split (studies/ompl_floor.py)
    assert list(floor.index) == ["rrtconnect_exact@ompl"] and floor.loc["rrtconnect_exact@ompl", "state_callbacks"] > 0
    assert floor.loc["rrtconnect_exact@ompl", "floor_us"] == pytest.approx(
        floor.loc["rrtconnect_exact@ompl", "solve_us"] - floor.loc["rrtconnect_exact@ompl", "crossings_us"])
    assert "the OMPL presets' floor" in text


def test_bench_cli(tmp_path, capsys):
    assert main(["bench", "--runs", "2", "--planners", "rrtconnect_exact", "--out", str(tmp_path)]) == 0
    assert "rrtconnect_exact" in capsys.readouterr().out
    assert main(["bench", "--runs", "2", "--planners", ""]) == 2
    assert "--planners" in capsys.readouterr().err
