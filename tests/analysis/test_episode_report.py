"""fluidbench.analysis.episode_report: the summary of a `fluidbench dynamic` folder (counts, Wilson and bootstrap
intervals, real-time share, deadline misses), its renderings and `fluidbench report DIR` on a dynamic folder."""

import io
import math

import numpy as np
import pandas as pd
import pytest

from fluidbench.analysis import episode_report as E
from fluidbench.analysis.report import bootstrap_median_ci, wilson_interval
from fluidbench.cli import main
from fluidbench.world.errors import InputError
from tests.analysis.episodes_data import config, table


# ------------------------------------------------------------------------------------------------ a real folder
def test_report_on_a_dynamic_folder(dynamic_dir, capsys):
    assert main(["report", str(dynamic_dir)]) == 0
    out = capsys.readouterr().out
    summary = dynamic_dir / "summary.md"
    assert summary.is_file() and out.strip() in summary.read_text()
    assert summary.read_text().startswith("# fluidbench report: closed-loop episodes")
    episodes = pd.read_parquet(dynamic_dir / "episodes.parquet")
    summary_table = E.episode_table(dynamic_dir)
    assert list(summary_table.columns) == [*E.GROUP_KEYS, *E.STATS]
    # one row per configuration; its counts are the folder's episodes
    assert set(zip(summary_table.preset, summary_table.policy)) == {("fluid", "reactive"),
                                                                   ("rrtconnect_exact", "on-invalid")}
    assert summary_table["episodes"].sum() == len(episodes) == 4
    for row in summary_table.itertuples():
        mine = episodes[(episodes.preset == row.preset) & (episodes.policy == row.policy)]
        assert row.episodes == len(mine)
        assert row.reached + row.collision + row.timeout + row.error == row.episodes
        assert row.reached == int((mine.outcome == "reached").sum())
        assert (row.success_lo, row.success_hi) == wilson_interval(row.reached, row.episodes)
        assert row.compute_p99_s_median == pytest.approx(float(np.median(mine.compute_p99_s)))
        assert row.compute_max_s_max == pytest.approx(float(mine.compute_max_s.max()))
        assert row.period_s == pytest.approx(0.01)
        assert row.ticks == int(mine.ticks.sum()) and row.deadline_misses == int(mine.deadline_misses.sum())
        assert f"{row.reached}/{row.episodes} = " in out


def test_report_formats_and_groupings(dynamic_dir, capsys):
    assert main(["report", str(dynamic_dir), "--format", "csv"]) == 0
    csv = pd.read_csv(io.StringIO(capsys.readouterr().out))
    assert list(csv.columns) == [*E.GROUP_KEYS, *E.STATS] and csv["episodes"].sum() == 4
    assert main(["report", str(dynamic_dir), "--format", "latex"]) == 0
    latex = capsys.readouterr().out
    assert r"\toprule" in latex and r"rrtconnect\_exact" in latex and r"\resizebox" in latex
    assert main(["report", str(dynamic_dir), "--by", "problem"]) == 0
    by_problem = dynamic_dir / "summary_by_problem.md"
    assert by_problem.is_file() and "dynamic-1-001-sliding-wall" in by_problem.read_text()
    assert len(E.episode_table(dynamic_dir, by="problem")) == 4  # 2 problems x 2 configurations


def test_metrics_is_for_run_folders(dynamic_dir, capsys):
    assert main(["report", str(dynamic_dir), "--metrics", "time_s"]) == 2
    assert "--metrics: applies to a folder written by `fluidbench run`" in capsys.readouterr().err


# ------------------------------------------------------------------------------------------------ synthetic
def test_counts_rates_and_intervals():
    outcomes = ["reached"] * 5 + ["collision"] * 2 + ["timeout", "error"]
    frame = table(config("fluid", "reactive", outcomes, p99=[0.002 * (i + 1) for i in range(9)]))
    frame.loc[5, "time_to_goal_s"] = 99.0  # a collision's time to goal (never written, but must not count)
    row = E.summarise(frame).iloc[0]
    assert (row.episodes, row.reached, row.collision, row.timeout, row.error) == (9, 5, 2, 1, 1)
    assert row.success_rate == pytest.approx(5 / 9)
    assert (row.success_lo, row.success_hi) == wilson_interval(5, 9)
    ttg = 5.0 + 0.1 * np.arange(5)  # reached episodes only
    assert row.time_to_goal_s_median == pytest.approx(float(np.median(ttg)))
    assert (row.time_to_goal_s_lo, row.time_to_goal_s_hi) == bootstrap_median_ci(ttg)
    p99 = 0.002 * np.arange(1, 10)
    assert row.compute_p99_s_median == pytest.approx(float(np.median(p99)))
    assert row.compute_max_s_max == pytest.approx(1.5 * 0.018)
    assert row.real_time == 5  # p99 2, 4, 6, 8, 10 ms <= dt = 10 ms (the boundary counts)
    assert row.real_time_rate == pytest.approx(5 / 9)


def test_real_time_mask_needs_a_compute_time_and_a_period():
    frame = table(config("fluid", "reactive", ["reached"] * 4, p99=[0.005, 0.01, 0.0100001, 0.001]))
    frame.loc[3, "compute_p99_s"] = math.nan  # an episode without a policy call
    assert E.real_time_mask(frame).tolist() == [True, True, False, False]


def test_deadline_misses_and_periods():
    a = config("fluid", "reactive", ["reached"] * 2, misses=5, ticks=100, period=0.01)
    b = config("fluid", "reactive", ["reached"], misses=1, ticks=300, period=0.02)
    row = E.summarise(table(a, b), ("preset",)).iloc[0]
    assert (row.deadline_misses, row.ticks) == (11, 500) and row.deadline_miss_rate == pytest.approx(11 / 500)
    assert math.isnan(row.period_s)  # mixed periods: no single dt
    assert E.summarise(table(a), ("preset",)).iloc[0].period_s == pytest.approx(0.01)


def test_rows_per_speed_scale_sorted_numerically_and_rendered():
    frame = table(*(config("fluid", "reactive", ["reached", "collision"], speed_scale=s) for s in (4.0, 0.5, 1.0)),
                  config("rrtconnect_exact", "on-invalid", ["timeout", "timeout"], speed_scale=1.0))
    summary = E.episode_table(frame)
    assert summary["speed_scale"].tolist() == [0.5, 1.0, 4.0, 1.0]
    text = E.render_episodes(summary)
    assert text.count("1/2 = 0.50") == 3 and "0/2 = 0.00" in text
    none_reached = summary[summary.preset == "rrtconnect_exact"].iloc[0]
    assert math.isnan(none_reached.time_to_goal_s_median)
    last = [c.strip() for c in text.splitlines()[-1].split("|")[1:-1]]
    assert last[0] == "rrtconnect_exact" and last[11] == "-"  # no time to goal where nothing was reached
    with pytest.raises(ValueError, match="unknown grouping"):
        E.episode_table(frame, by="planet")
    with pytest.raises(ValueError, match="unknown format"):
        E.render_episodes(summary, "html")


def test_folders_that_are_not_finished_dynamic_folders(tmp_path, dynamic_dir):
    assert E.result_kind(dynamic_dir) == "episodes"
    interrupted = tmp_path / "cut"
    interrupted.mkdir()
    (interrupted / "episodes.jsonl").write_text('{"a": 1}\n{"a": 2}\n')
    (interrupted / "meta.json").write_text('{"command": "fluidbench dynamic --out cut"}')
    with pytest.raises(InputError, match=r"interrupted: 2 episodes stored.*`fluidbench dynamic --out cut --resume`"):
        E.result_kind(interrupted)
    with pytest.raises(InputError, match="not a result folder .*fluidbench dynamic --out DIR"):
        E.result_kind(tmp_path)
    with pytest.raises(InputError, match="not a dynamic folder"):
        E.finished_episodes_dir(tmp_path)


def test_time_to_goal_is_over_reached_episodes_and_censored_at_the_horizon():
    """A configuration that never reaches the goal has no time to goal; its censored time is the horizon."""
    episodes = table(config("fluid", "reactive", ["reached", "reached", "collision"], ttg=5.0),
                     config("crasher", "on-invalid", ["collision"] * 3))
    rows = E.summarise(episodes, ("preset",)).set_index("preset")
    assert rows.loc["fluid", "time_to_goal_s_median"] == pytest.approx(5.05)  # 5.0 and 5.1 s
    assert rows.loc["fluid", "time_to_goal_censored_s_median"] == pytest.approx(5.1)  # 5.0, 5.1, 20 s
    assert np.isnan(rows.loc["crasher", "time_to_goal_s_median"])
    assert rows.loc["crasher", "time_to_goal_censored_s_median"] == 20.0
    text = E.render_episodes(E.episode_table(episodes))
    assert "time to goal (s, miss = horizon)" in text


def test_the_console_summary_counts_successes_and_the_median_p99():
    """fluidbench dynamic's closing table: one row per (preset, policy, speed scale), the episodes, the success
    share and the median p99 per tick in ms."""
    frame = table(config("fluid", "reactive", ["reached", "reached", "collision"], p99=[0.002, 0.004, 0.009]),
                  config("rrtconnect_exact", "on-invalid", ["timeout"], p99=[0.03]))
    lines = E.console_summary(frame).splitlines()
    assert [c.strip() for c in lines[0].split("|")[1:-1]] == [
        "preset", "policy", "speed_scale", "episodes", "success", "compute_p99_ms"]
    rows = [[c.strip() for c in line.split("|")[1:-1]] for line in lines[2:]]
    assert rows == [["fluid", "reactive", "1", "3", "0.667", "4"], ["rrtconnect_exact", "on-invalid", "1", "1", "0", "30"]]
