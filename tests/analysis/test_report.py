"""fluidbench.analysis.report: Wilson and bootstrap intervals, the tidy report table, best marks, rendering, write_report."""

import io
import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from fluidbench.analysis import report as R
from fluidbench.bench.results import to_frame

Z95 = float(stats.norm.ppf(0.975))


def wilson_closed_form(k, n, z):
    p = k / n
    c = (2 * n * p + z * z) / (2 * (n + z * z))
    h = z * math.sqrt(z * z + 4 * n * p * (1 - p)) / (2 * (n + z * z))
    return c - h, c + h


# ----------------------------------------------------------------------------------------------- wilson


@pytest.mark.parametrize("k,n", [(0, 10), (10, 10), (5, 10), (1, 3), (37, 50), (0, 1)])
def test_wilson_matches_closed_form_and_scipy(k, n):
    lo, hi = R.wilson_interval(k, n)
    ref = wilson_closed_form(k, n, 1.96)
    assert lo == pytest.approx(max(0.0, ref[0]), abs=1e-12)
    assert hi == pytest.approx(min(1.0, ref[1]), abs=1e-12)
    ci = stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    lo, hi = R.wilson_interval(k, n, z=Z95)
    assert (lo, hi) == pytest.approx((ci.low, ci.high), abs=1e-12)


def test_wilson_hand_values():
    # 0/10: [0, z^2/(n+z^2)]; 10/10 mirrors it; 5/10 is symmetric about 0.5
    z2 = 1.96 ** 2
    assert R.wilson_interval(0, 10) == pytest.approx((0.0, z2 / (10 + z2)), abs=1e-12)
    assert R.wilson_interval(10, 10) == pytest.approx((10 / (10 + z2), 1.0), abs=1e-12)
    assert R.wilson_interval(0, 10)[1] == pytest.approx(0.277540, abs=1e-6)
    lo, hi = R.wilson_interval(5, 10)
    assert lo + hi == pytest.approx(1.0, abs=1e-12)
    assert (lo, hi) == pytest.approx((0.236590, 0.763410), abs=1e-6)


def test_wilson_empty_and_bad():
    lo, hi = R.wilson_interval(0, 0)
    assert math.isnan(lo) and math.isnan(hi)
    with pytest.raises(ValueError):
        R.wilson_interval(4, 3)


# ----------------------------------------------------------------------------------------------- bootstrap


def test_bootstrap_contains_median_and_is_deterministic():
    x = np.random.default_rng(42).normal(5.0, 1.0, size=60)
    lo, hi = R.bootstrap_median_ci(x, seed=3)
    assert lo <= np.median(x) <= hi
    assert hi - lo < 1.5
    assert R.bootstrap_median_ci(x, seed=3) == (lo, hi)
    assert R.bootstrap_median_ci(list(x), seed=3) == (lo, hi)
    assert R.bootstrap_median_ci(x, seed=4) != (lo, hi)
    # NaNs are dropped, not propagated
    assert R.bootstrap_median_ci(np.r_[x, np.nan, np.nan], seed=3) == (lo, hi)
    # a wider level gives a wider (or equal) interval
    lo99, hi99 = R.bootstrap_median_ci(x, seed=3, level=0.99)
    assert lo99 <= lo and hi99 >= hi


def test_bootstrap_edge_cases():
    assert all(math.isnan(v) for v in R.bootstrap_median_ci([]))
    assert all(math.isnan(v) for v in R.bootstrap_median_ci([np.nan]))
    assert R.bootstrap_median_ci([2.5]) == (2.5, 2.5)
    assert R.bootstrap_median_ci(pd.Series([1, 2, pd.NA], dtype="Int64"))[0] >= 1.0
    assert R.bootstrap_median_ci([7.0] * 9) == (7.0, 7.0)


# ----------------------------------------------------------------------------------------------- the table


def _row(preset, query, run, solved, *, solvable=True, valid=True, time_s=0.01, length=5.0, clearance=0.1,
         checks=100, problem="p1"):
    base = dict(suite="default", family="fam", problem=problem, query=query, solvable=solvable, preset=preset,
                planner=preset, params="{}", seed=1 + run, run=run, message="", time_s=time_s, cpu_s=time_s,
                checks=checks, budget_s=1.0)
    if solved:
        base.update(status="EXACT_SOLUTION", solved=True, valid=valid, path_length=length,
                    path_length_simplified=0.8 * length, ee_path_length=2 * length, smoothness=0.5,
                    smoothness_raw=0.6, clearance_min=clearance, waypoints=10)
    else:  # failures: no path, so every path metric is missing (NaN), never 0
        base.update(status="TIMEOUT", solved=False, valid=pd.NA)
    return base


@pytest.fixture
def runs():
    rows = []
    # preset "fast": 10 runs on q1, all solved, one of them fails the strict re-check
    for i in range(10):
        rows.append(_row("fast", "q1", i, True, valid=(i != 0), time_s=0.010 + 0.001 * i, length=5.0 + 0.1 * i,
                         clearance=0.05, checks=0))
    # preset "slow": 10 runs on q1, 6 solved (all valid), 4 timeouts with NaN metrics
    for i in range(10):
        solved = i < 6
        rows.append(_row("slow", "q1", i, solved, time_s=(0.5 if solved else 1.0), length=4.0 + 0.1 * i,
                         clearance=0.2, checks=1000 + i))
    # q_blocked is labelled unsolvable: both presets "fail" on it, and it must not count anywhere
    for preset in ("fast", "slow"):
        for i in range(5):
            rows.append(_row(preset, "q_blocked", i, False, solvable=False, time_s=9.0, checks=99999))
    # q2 has no label (NA = unknown = treated as solvable): one solved run per preset
    rows.append(_row("fast", "q2", 0, True, solvable=pd.NA, time_s=0.02, length=6.0, clearance=0.05, checks=0))
    rows.append(_row("slow", "q2", 0, True, solvable=pd.NA, time_s=0.4, length=3.0, clearance=0.3, checks=500))
    return to_frame(rows)


def test_report_table_rates_and_medians(runs):
    t = R.report_table(runs)
    assert list(t.columns[:4]) == ["family", "problem", "preset", "runs"]
    for m in R.METRICS:
        for s in ("median", "iqr", "lo", "hi"):
            assert f"{m}_{s}" in t.columns
    assert list(t["preset"]) == ["fast", "slow"]
    fast, slow = t.iloc[0], t.iloc[1]
    # q_blocked excluded, q2 (unlabelled) included
    assert fast["runs"] == 11 and slow["runs"] == 11
    assert fast["success_rate"] == pytest.approx(1.0)
    assert fast["valid_rate"] == pytest.approx(10 / 11)
    assert slow["success_rate"] == pytest.approx(7 / 11)
    assert slow["valid_rate"] == pytest.approx(7 / 11)
    assert (fast["success_lo"], fast["success_hi"]) == pytest.approx(R.wilson_interval(11, 11))
    assert (slow["valid_lo"], slow["valid_hi"]) == pytest.approx(R.wilson_interval(7, 11))
    # time over valid runs only (fast's run 0 failed the re-check), never the excluded 9 s ones
    assert fast["valid_runs"] == 10 and slow["valid_runs"] == 7
    fast_times = [0.010 + 0.001 * i for i in range(1, 10)] + [0.02]
    assert fast["time_s_median"] == pytest.approx(np.median(fast_times))
    assert fast["time_s_iqr"] == pytest.approx(np.percentile(fast_times, 75) - np.percentile(fast_times, 25))
    assert slow["time_s_median"] == pytest.approx(0.5)
    assert fast["time_s_lo"] <= fast["time_s_median"] <= fast["time_s_hi"]
    # time to a valid path: every run, a failed or invalid one as its budget (1 s)
    assert fast["time_censored_s_median"] == pytest.approx(np.median(fast_times + [1.0]))
    assert slow["time_censored_s_median"] == pytest.approx(np.median([0.5] * 6 + [1.0] * 4 + [0.4]))
    assert fast["budget_s"] == 1.0
    # path metrics over solved runs only
    slow_len = [4.0 + 0.1 * i for i in range(6)] + [3.0]
    assert slow["path_length_median"] == pytest.approx(np.median(slow_len))
    assert slow["path_length_simplified_median"] == pytest.approx(0.8 * np.median(slow_len))
    assert slow["ee_path_length_median"] == pytest.approx(2 * np.median(slow_len))
    assert slow["clearance_min_median"] == pytest.approx(0.2)
    assert slow["smoothness_median"] == pytest.approx(0.5) and slow["smoothness_iqr"] == pytest.approx(0.0)
    # checks over all eligible runs
    assert slow["checks_median"] == pytest.approx(np.median([1000 + i for i in range(10)] + [500]))
    assert fast["checks_median"] == 0.0


def test_report_table_by_query(runs):
    t = R.report_table(runs, by="query")
    assert list(t.columns[:5]) == ["family", "problem", "query", "preset", "runs"]
    assert list(zip(t["query"], t["preset"])) == [("q1", "fast"), ("q1", "slow"), ("q2", "fast"), ("q2", "slow")]
    q2_fast = t.iloc[2]
    assert q2_fast["runs"] == 1 and q2_fast["path_length_median"] == 6.0
    assert (q2_fast["path_length_lo"], q2_fast["path_length_hi"]) == (6.0, 6.0)
    assert q2_fast["path_length_iqr"] == 0.0
    assert "q_blocked" not in set(t["query"])


def test_group_with_no_solved_run_has_nan_path_metrics(runs):
    rows = [_row("never", "q1", i, False, time_s=1.0, checks=10) for i in range(4)]
    t = R.report_table(pd.concat([runs, to_frame(rows)], ignore_index=True))
    never = t[t["preset"] == "never"].iloc[0]
    assert never["success_rate"] == 0.0 and never["runs"] == 4 and never["valid_runs"] == 0
    assert math.isnan(never["time_s_median"])  # no valid run: no time, never the time it took to fail
    assert never["time_censored_s_median"] == 1.0  # every run censored at the 1 s budget
    for m in ("path_length", "path_length_simplified", "ee_path_length", "smoothness", "clearance_min"):
        for s in ("median", "iqr", "lo", "hi"):
            assert math.isnan(never[f"{m}_{s}"])
    marks = R.best_marks(t)
    i = never.name
    assert not marks.loc[i, ["path_length_median", "clearance_min_median", "success_rate"]].any()
    assert not marks.loc[i, "checks_median"]  # fast's median is 0 checks
    assert marks.loc[i, "time_s_median"] == False  # noqa: E712  (fast is faster)


def test_best_marks(runs):
    t = R.report_table(runs)
    marks = R.best_marks(t)
    f, s = t.index[t["preset"] == "fast"][0], t.index[t["preset"] == "slow"][0]
    assert marks.loc[f, "success_rate"] and not marks.loc[s, "success_rate"]
    assert marks.loc[f, "valid_rate"] and not marks.loc[s, "valid_rate"]
    assert marks.loc[f, "time_s_median"] and not marks.loc[s, "time_s_median"]
    assert marks.loc[f, "checks_median"] and not marks.loc[s, "checks_median"]
    assert marks.loc[s, "path_length_median"] and not marks.loc[f, "path_length_median"]
    assert marks.loc[s, "clearance_min_median"] and not marks.loc[f, "clearance_min_median"]  # higher is better
    # a tie: both presets have smoothness 0.5 -> both marked
    assert marks.loc[f, "smoothness_median"] and marks.loc[s, "smoothness_median"]
    d = marks.stack().to_dict()
    assert bool(d[(f, "success_rate")]) and not bool(d[(s, "success_rate")])


def test_best_marks_nan_never_best_and_groups():
    t = pd.DataFrame({
        "family": ["f"] * 5, "problem": ["a", "a", "a", "b", "c"], "preset": ["x", "y", "z", "x", "x"],
        "success_rate": [np.nan, 0.5, 0.5, 1.0, 1.0], "valid_rate": [np.nan, np.nan, np.nan, 0.0, 1.0],
        "time_s_median": [np.nan, 2.0, 1.0, 5.0, 0.1], "clearance_min_median": [np.nan, 0.1, np.nan, 3.0, 9.0],
    })
    # problem "b" and "c" are groups of one: nothing to compare, nothing marked
    t.loc[3, "problem"] = "b"
    m = R.best_marks(t)
    assert list(m.columns) == ["success_rate", "valid_rate", "time_s_median", "clearance_min_median"]
    assert not m.loc[0].any()  # the all-NaN row
    assert m.loc[1, "success_rate"] and m.loc[2, "success_rate"]  # tie
    assert not m["valid_rate"].any()  # all NaN in group a
    assert m.loc[2, "time_s_median"] and not m.loc[1, "time_s_median"]
    assert m.loc[1, "clearance_min_median"] and not m.loc[2, "clearance_min_median"]
    assert not m.loc[[3, 4]].any().any()


# ----------------------------------------------------------------------------------------------- rendering


def test_render_md(runs):
    t = R.report_table(runs)
    md = R.render(t, "md")
    lines = md.splitlines()
    assert "time (ms)" in lines[0] and "path length (rad)" in lines[0] and "success" in lines[0]
    assert "time IQR (ms)" in lines[0]
    fast_line = next(line for line in lines if "| fast" in line)
    slow_line = next(line for line in lines if "| slow" in line)
    lo, hi = R.wilson_interval(11, 11)
    assert f"**1.00** [{lo:.2f}, {hi:.2f}]" in fast_line
    lo, hi = R.wilson_interval(7, 11)
    assert f"0.64 [{lo:.2f}, {hi:.2f}]" in slow_line and "**0.64**" not in slow_line
    # time in ms: slow median 0.5 s -> 500 ms
    assert "500 [" in slow_line
    assert "**15.5** [" in fast_line  # median of the valid 11..19 ms and 20 ms, 3 significant digits
    assert "**0.200** [0.200, 0.200]" in slow_line  # best clearance


def test_render_md_missing_values(runs):
    rows = [_row("never", "q1", i, False, time_s=1.0, checks=10) for i in range(4)]
    t = R.report_table(pd.concat([runs, to_frame(rows)], ignore_index=True))
    never_line = next(line for line in R.render(t, "md").splitlines() if "| never" in line)
    cells = [c.strip() for c in never_line.strip("|").split("|")]
    assert cells.count("-") >= 10 and "nan" not in never_line.lower()


def test_render_latex(runs):
    tex = R.render(R.report_table(runs, by="query"), "latex")
    lines = tex.splitlines()
    assert lines[0].startswith("% needs \\usepackage{booktabs,graphicx}") and lines[1] == r"\resizebox{\linewidth}{!}{%"
    assert lines[2] == r"\begin{tabular}{llll" + "r" * 9 + "}"  # runs, checker, 2 rates, valid n, LATEX_METRICS
    assert r"\toprule" in tex and r"\midrule" in tex and r"\bottomrule" in tex and tex.rstrip().endswith(
        r"\end{tabular}}")
    assert r"\textbf{1.00}" in tex
    assert "q\\_blocked" not in tex
    body = [line for line in tex.splitlines() if line.endswith(r"\\")]
    assert all("_" not in line.replace(r"\_", "") for line in body)
    assert "time (ms)" in body[0]
    # every body row has the same number of cells as the header
    assert len({line.count(" & ") for line in body}) == 1
    assert R.latex_escape("a_b & 50% #1") == r"a\_b \& 50\% \#1"


def test_render_latex_escapes_names():
    rows = [_row("my_preset", "q1", i, True, problem="two_links") for i in range(3)]
    rows += [_row("other_one", "q1", i, True, problem="two_links", time_s=0.5) for i in range(3)]
    tex = R.render(R.report_table(to_frame(rows)), "latex")
    assert r"my\_preset" in tex and r"two\_links" in tex and r"other\_one" in tex


def test_render_csv_is_raw(runs):
    t = R.report_table(runs)
    csv = R.render(t, "csv")
    assert csv.splitlines()[0].split(",") == list(t.columns)
    back = pd.read_csv(io.StringIO(csv))
    assert back["valid_rate"].iloc[0] == t["valid_rate"].iloc[0]  # full precision (10/11)
    assert back["time_s_median"].iloc[1] == 0.5  # seconds, not ms
    assert "**" not in csv


def test_render_bad_format(runs):
    with pytest.raises(ValueError):
        R.render(R.report_table(runs), "html")
    with pytest.raises(ValueError):
        R.render(R.report_table(runs), "md", metrics=("bogus",))


def test_report_table_by_family_pools_the_problems_of_a_family(runs):
    other = to_frame([_row("fast", "q1", i, i < 2, problem="p2") for i in range(4)])
    both = pd.concat([runs, other], ignore_index=True)
    t = R.report_table(both, by="family")
    assert list(t.columns[:3]) == ["family", "preset", "runs"] and "problem" not in t.columns
    fast = t[t["preset"] == "fast"].iloc[0]
    assert fast["runs"] == 11 + 4 and fast["success_rate"] == pytest.approx((11 + 2) / 15)
    by_problem = R.report_table(both)
    assert sorted(by_problem[by_problem["preset"] == "fast"]["problem"]) == ["p1", "p2"]
    md = R.render(t, "md")
    assert "| family" in md.splitlines()[0] and "problem" not in md.splitlines()[0]
    assert "**0.87**" in md  # fast's pooled 13/15 beats slow's 7/11, compared within the family
    with pytest.raises(ValueError, match="unknown grouping 'preset'"):
        R.report_table(both, by="preset")


def test_query_key_includes_its_problem(runs):
    """The same query name in two problems is two rows, not one pooled row."""
    other = to_frame([_row("fast", "q1", i, False, problem="p2") for i in range(3)])
    t = R.report_table(pd.concat([runs, other], ignore_index=True), by="query")
    q1_fast = t[(t["query"] == "q1") & (t["preset"] == "fast")]
    assert sorted(q1_fast["problem"]) == ["p1", "p2"]
    assert list(q1_fast.sort_values("problem")["success_rate"]) == [1.0, 0.0]


def test_write_report_metrics_narrow_the_text_not_the_summary(tmp_path, runs):
    runs.to_parquet(tmp_path / "runs.parquet", index=False)
    narrow = R.write_report(tmp_path, metrics=("time_s",))
    header = narrow.splitlines()[0]
    assert "time (ms)" in header and "path length" not in header
    assert "path length (rad)" in (tmp_path / "summary.md").read_text(encoding="utf-8")
    tex = R.write_report(tmp_path, fmt="latex", metrics=("path_length",))
    assert "path length" in tex and "time (ms)" not in tex
    R.write_report(tmp_path, by="family")
    assert (tmp_path / "summary_by_family.md").read_text(encoding="utf-8").startswith("# fluidbench report")


def test_render_subset_of_metrics(runs):
    md = R.render(R.report_table(runs), "md", metrics=("time_s", "path_length"), iqr=False)
    header = md.splitlines()[0]
    assert "time (ms)" in header and "path length (rad)" in header
    assert "checks" not in header and "IQR" not in header


def test_write_report(tmp_path, runs):
    runs.to_parquet(tmp_path / "runs.parquet", index=False)
    text = R.write_report(tmp_path)
    summary = (tmp_path / "summary.md").read_text(encoding="utf-8")
    assert summary.startswith("# fluidbench report")
    assert text in summary and "**1.00**" in text
    by_q = R.write_report(tmp_path, by="query")
    assert "q2" in by_q and (tmp_path / "summary_by_query.md").is_file()
    assert (tmp_path / "summary.md").read_text(encoding="utf-8") == summary  # not overwritten
    tex = R.write_report(tmp_path, fmt="latex")
    assert r"\begin{tabular}" in tex.splitlines()[2]
    csv = R.write_report(tmp_path, fmt="csv")
    assert csv.startswith("family,problem,preset,runs,")
    with pytest.raises(FileNotFoundError):
        R.write_report(tmp_path / "nowhere")


def test_best_marks_never_a_preset_that_solved_nothing_and_checks_per_checker():
    t = pd.DataFrame({
        "family": ["f"] * 4, "problem": ["a"] * 4, "preset": ["dead", "fcl1", "fcl2", "exact"],
        "checker": ["fcl", "fcl", "fcl", "exact"], "success_rate": [0.0, 1.0, 1.0, 1.0],
        "valid_rate": [0.0, 1.0, 1.0, 1.0], "time_s_median": [1e-4, 2e-3, 3e-3, 1e-3],
        "checks_median": [5.0, 1600.0, 1700.0, 900.0], "smoothness_median": [np.nan, 0.11, 8e-12, 2.0],
    })
    m = R.best_marks(t)
    assert not m.loc[0, "time_s_median"] and not m.loc[0, "checks_median"]  # solved nothing: never best
    assert m.loc[3, "time_s_median"] and not m.loc[1, "time_s_median"]
    assert m.loc[1, "checks_median"] and not m.loc[2, "checks_median"]  # among the fcl presets
    assert not m.loc[3, "checks_median"]  # alone in its checker kind: nothing to compare
    # two straight lines (0.11 vs 8e-12) tie within SMOOTHNESS_FLOOR; 2.0 is rougher than both
    assert m.loc[1, "smoothness_median"] and m.loc[2, "smoothness_median"] and not m.loc[3, "smoothness_median"]


def test_report_table_carries_the_checker_and_fluid_work(runs):
    runs = runs.copy()
    runs["checker"] = np.where(runs["preset"] == "fast", "exact", "fcl")
    runs["field_evals"] = np.where(runs["preset"] == "fast", 700.0, np.nan)
    t = R.report_table(runs)
    assert dict(zip(t["preset"], t["checker"])) == {"fast": "exact", "slow": "fcl"}
    assert t.loc[t["preset"] == "fast", "field_evals_median"].iloc[0] == 700.0
    assert np.isnan(t.loc[t["preset"] == "slow", "field_evals_median"].iloc[0])
    assert "field_evals_median" not in R.best_marks(t).columns


# ----------------------------------------------------------------------------------------------- edges found by mutation


def test_numbers_are_printed_to_three_significant_digits():
    assert R._num(15.04) == "15.0" and R._num(-0.0123) == "-0.0123" and R._num(0.0) == "0"
    assert R._num(1.23e-7) == "0.000000" and R._num(1.23e-6) == "0.000001"  # at most 6 decimals
    # a value that rounds to zero at the given decimals prints as "0" only with no decimals ("-0" never)
    assert R._num(-0.2, 0) == "0" and R._num(-5.0, 0) == "-5" and R._num(-1.0, 0) == "-1" and R._num(1.0, 0) == "1"
    assert R._num(0.0001, 3) == "0.000" and R._num(0.01, 1) == "0.0"
    assert R._num(float("nan")) == "" and R._num(float("inf")) == ""
    plain = lambda s: s  # noqa: E731
    assert R._cell("1", "0.5", "2", plain, "-") == "1 [0.5, 2]"
    assert R._cell("1", "", "2", plain, "-") == "1" and R._cell("1", "0.5", "", plain, "-") == "1"
    assert R._cell("", "0.5", "2", plain, "-") == "-"


def test_render_md_prints_time_intervals_and_iqr_in_ms_and_the_checker(runs):
    runs = runs.copy()
    runs["checker"] = np.where(runs["preset"] == "fast", "exact", "fcl")
    t = R.report_table(runs)
    fast_line = next(line for line in R.render(t, "md").splitlines() if "| fast" in line)
    cells = [c.strip() for c in fast_line.strip("|").split("|")]
    assert cells[cells.index("fast") + 2] == "exact"  # preset, runs, checker
    fast = t[t["preset"] == "fast"].iloc[0]
    lo, hi = 1e3 * fast["time_s_lo"], 1e3 * fast["time_s_hi"]
    assert f"**15.5** [{lo:.1f}, {hi:.1f}]" in cells  # the interval to the median's precision, in ms
    assert R._num(1e3 * fast["time_s_iqr"]) in cells and 1e3 * fast["time_s_iqr"] > 1.0


def test_report_table_sorts_its_groups_and_keeps_missing_keys_apart(runs):
    shuffled = runs.sample(frac=1.0, random_state=3).reset_index(drop=True)
    np.testing.assert_array_equal(R.report_table(shuffled, by="query")[["query", "preset"]].to_numpy(),
                                  R.report_table(runs, by="query")[["query", "preset"]].to_numpy())
    unnamed = runs.copy()
    unnamed["family"] = pd.NA
    unnamed.loc[unnamed["query"] == "q2", "problem"] = "p2"
    t = R.report_table(unnamed)  # (NA, p1) and (NA, p2): two groups per preset, not one
    assert list(zip(t["problem"], t["preset"])) == [("p1", "fast"), ("p1", "slow"), ("p2", "fast"), ("p2", "slow")]
    assert t["family"].isna().all() and list(t["runs"]) == [10, 10, 1, 1]
    assert t["preset"].dtype == "string" and t["problem"].dtype == "string"


def test_report_table_without_a_metric_column_or_any_eligible_run(runs):
    t = R.report_table(runs.drop(columns=["field_evals", "models"], errors="ignore").drop(columns=["smoothness"]))
    for stat in ("median", "iqr", "lo", "hi"):
        assert t[f"smoothness_{stat}"].isna().all() and t[f"field_evals_{stat}"].isna().all()
    assert t["time_s_median"].notna().all()
    empty = R.report_table(runs[runs["solvable"].eq(False).fillna(False)])  # only the unsolvable query
    assert empty.empty and empty["time_s_median"].dtype == float and empty["success_rate"].dtype == float
    assert empty["runs"].dtype == "int64" and empty["preset"].dtype == "string"


def test_a_solved_run_whose_recheck_is_unknown_is_not_valid(runs):
    runs = runs.copy()
    runs["valid"] = runs["valid"].astype(object)
    runs.loc[(runs["preset"] == "slow") & runs["solved"].astype(bool) & (runs["query"] == "q1"), "valid"] = pd.NA
    slow = R.report_table(runs).set_index("preset").loc["slow"]
    assert slow["success_rate"] == pytest.approx(7 / 11) and slow["valid_rate"] == pytest.approx(1 / 11)


def test_best_marks_ties_within_rtol_unknown_success_and_missing_keys():
    t = pd.DataFrame({
        "family": [pd.NA] * 6, "problem": ["a", "a", "a", "b", "b", "b"], "preset": ["x", "y", "z"] * 2,
        "success_rate": [1.0, 1.0, np.nan, 1.0, 1.0, 1.0],
        "time_s_median": [1.0, 1.0 + 1e-12, 0.5, 3.0, 4.0, 5.0],
    })
    m = R.best_marks(t)
    assert m.loc[0, "time_s_median"] and m.loc[1, "time_s_median"]  # equal within rtol = 1e-9: both best
    assert not m.loc[2, "time_s_median"]  # unknown success rate: not a solution's time
    assert m.loc[3, "time_s_median"] and not m.loc[4:5, "time_s_median"].any()  # (NA, b) is its own group
    assert not R.best_marks(t.assign(time_s_median=[1.0, 1.001, np.nan, 3.0, 4.0, 5.0])).loc[1, "time_s_median"]


def test_a_planner_that_fails_fast_shows_no_time_and_its_censored_time_at_the_budget(runs):
    """A preset whose every run gives up at once (approximate, 0.03 ms) has no time in any column below a solver's."""
    quitter = [dict(_row("quitter", "q1", i, True, valid=False, time_s=3e-5), status="APPROXIMATE_SOLUTION",
                    solved=False) for i in range(10)]
    t = R.report_table(pd.concat([runs, to_frame(quitter)], ignore_index=True))
    q, fast = t[t["preset"] == "quitter"].iloc[0], t[t["preset"] == "fast"].iloc[0]
    assert math.isnan(q["time_s_median"]) and q["valid_runs"] == 0
    assert q["time_censored_s_median"] == 1.0 > fast["time_censored_s_median"]
    marks = R.best_marks(t)
    assert not marks.loc[q.name, ["time_s_median", "time_censored_s_median"]].any()
    line = next(line for line in R.render(t, "md").splitlines() if "| quitter" in line)
    cells = [c.strip() for c in line.strip("|").split("|")]
    assert cells[cells.index("quitter") + 5] == "0"  # valid n
    assert cells[cells.index("quitter") + 6] == "-"  # time (ms): no valid run
    assert cells[cells.index("quitter") + 8].startswith(">= 1000 [")  # time to valid: half or more failed


def test_report_by_tier_groups_each_family_by_difficulty(runs):
    tiers = {"q1": "hard", "q2": pd.NA, "q_blocked": "easy"}
    tiered = runs.assign(tier=runs["query"].map(tiers).astype("string"))
    t = R.report_table(tiered, by="tier")
    assert list(t.columns[:3]) == ["family", "tier", "preset"]
    assert list(zip(t["tier"], t["preset"])) == [("hard", "fast"), ("hard", "slow")]  # q2 has no tier, q_blocked unsolvable
    assert t.iloc[0]["runs"] == 10
    with pytest.raises(ValueError, match="no tier column"):
        R.report_table(runs.drop(columns="tier", errors="ignore"), by="tier")
    assert R.SUMMARY_FILES["tier"] == "summary_by_tier.md"


def test_render_compact_is_at_most_100_columns_and_names_every_problem(runs):
    long = [_row("rrtconnect_exact@0.03", "q1", i, True, problem="a_problem_with_a_long_name", time_s=0.123456)
            for i in range(10)]
    text = R.render_compact(R.report_table(pd.concat([runs, to_frame(long)], ignore_index=True)))
    assert max(len(line) for line in text.splitlines()) <= 100
    assert "p1 (fam)" in text and "a_problem_with_a_long_name (fam)" in text
    fast = next(line for line in text.splitlines() if line.strip().startswith("fast"))
    assert "10/11" in fast and "15.5" in fast
