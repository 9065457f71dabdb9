"""The shared statistics (fluidbench.analysis.stats): valid-run times, censored times, the minimum-evidence rule."""

import math

import numpy as np
import pandas as pd
import pytest

from fluidbench.analysis import stats as S
from fluidbench.bench.results import to_frame


def _frame(solved, valid, status=None):
    data = {"solved": pd.array(solved, dtype="boolean"), "valid": pd.array(valid, dtype="boolean")}
    if status is not None:
        data["status"] = status
    return pd.DataFrame(data)


def test_valid_mask_needs_solved_and_valid_and_reads_na_as_false():
    f = _frame([True, True, False, None, True], [True, False, True, True, None])
    assert S.valid_mask(f).tolist() == [True, False, False, False, False]
    assert S.solved_mask(f).tolist() == [True, True, False, False, True]


def test_solved_falls_back_on_the_status_where_solved_is_na():
    f = _frame([None, None, True], [True, True, True], status=["EXACT_SOLUTION", "TIMEOUT", "TIMEOUT"])
    assert S.solved_mask(f).tolist() == [True, False, True]
    assert S.valid_mask(f).tolist() == [True, False, True]
    assert S.valid_mask(pd.DataFrame({"solved": [True]})).tolist() == [False]  # no re-check column: nothing valid


def test_censored_times_put_the_budget_in_place_of_every_failure():
    t = S.censored_times([0.1, 0.2, 0.05, np.nan], [True, False, True, False], 1.0)
    np.testing.assert_array_equal(t, [0.1, 1.0, 0.05, 1.0])
    per_run = S.censored_times([0.1, 0.2], [False, False], pd.Series([2.0, 3.0]))
    np.testing.assert_array_equal(per_run, [2.0, 3.0])
    assert math.isnan(S.censored_times([np.nan], [True], 1.0)[0])  # a valid run without a time stays unknown


def test_a_fail_fast_planner_never_gets_a_time_below_a_solver():
    """Failures in 0.03 ms: no valid-run time at all, and a censored median at the budget, above any solver's."""
    quitter = S.Stat.of(np.array([3e-5] * 10)[S.valid_mask(_frame([False] * 10, [False] * 10))])
    assert quitter.n == 0 and quitter.text() == "-"
    quit_censored = S.Stat.of(S.censored_times([3e-5] * 10, [False] * 10, 1.0))
    solver_censored = S.Stat.of(S.censored_times([5e-4] * 10, [True] * 10, 1.0))
    assert quit_censored.median == 1.0 > solver_censored.median == 5e-4


def test_stat_of_drops_missing_values_and_is_seeded():
    a = S.Stat.of([1.0, 2.0, np.nan, None, 3.0, 4.0, 10.0])
    assert (a.median, a.n) == (3.0, 5) and a.lo <= a.median <= a.hi
    assert a == S.Stat.of([1.0, 2.0, 3.0, 4.0, 10.0])
    assert S.Stat.of([]).n == 0 and math.isnan(S.Stat.of([]).median)
    assert S.Stat.of([0.002, 0.003]).text(1e3, " ms").endswith(" ms")


@pytest.mark.parametrize("counts, expected", [
    ([10, 10], "holds"),                         # exactly the minimum on both sides
    ([S.MIN_EVIDENCE, 50], "holds"),
    ([11, 30], "holds"),                         # above the minimum everywhere
    ([9, 10], "inconclusive (n = 9)"),           # one run short on one side
    ([10, 9], "inconclusive (n = 9)"),           # ... or on the other: the same rule both ways
    ([1, 30, 2], "inconclusive (n = 1)"),        # K is the smallest count
    ([], "holds"),                               # nothing compared: the verdict already says so
])
def test_evidence_verdict_in_both_directions(counts, expected):
    assert S.evidence_verdict(counts, "holds") == expected


def test_inconclusive_texts_and_the_rule_text_name_the_minimum():
    assert S.inconclusive(3) == "inconclusive (n = 3)" and S.INCONCLUSIVE == "inconclusive"
    assert str(S.MIN_EVIDENCE) in S.EVIDENCE_RULE and "inconclusive (n = K)" in S.EVIDENCE_RULE
    assert S.evidence_verdict([S.MIN_EVIDENCE - 1], "does not hold", minimum=S.MIN_EVIDENCE - 1) == "does not hold"


def test_as_float_and_flag_read_missing_values():
    np.testing.assert_array_equal(S.as_float(pd.Series([1, None, "x"], dtype=object)), [1.0, np.nan, np.nan])
    assert S.flag(pd.Series([True, None, False], dtype="boolean")).tolist() == [True, False, False]


def test_valid_mask_on_a_run_table():
    rows = [dict(preset="a", solved=True, valid=True, status="EXACT_SOLUTION"),
            dict(preset="a", solved=True, valid=False, status="EXACT_SOLUTION"),
            dict(preset="a", solved=False, status="TIMEOUT")]
    assert S.valid_mask(to_frame(rows)).tolist() == [True, False, False]


@pytest.mark.parametrize("value, text", [
    (0.0, "0"), (100.0, "100"), (99.94, "99.9"), (250.4, "250"), (-0.5, "-0.5"), (1e-3, "0.001"),
    (9.99e-4, "9.99e-04"), (1.0, "1"), (np.nan, "-"), (np.inf, "-"),
])
def test_numbers_are_written_with_three_significant_digits(value, text):
    assert S.number_text(value) == text


def test_a_stat_is_written_as_median_and_interval_scaled():
    assert S.Stat(0.002, 0.001, 0.003, 5).text(1e3, " ms") == "2 [1, 3] ms"
    assert S.Stat(1.5, 1.0, 2.0, 3).text() == "1.5 [1, 2]"  # scale 1 by default
    assert S.Stat(0.0, 0.0, 0.0, 2).text() == "0 [0, 0]"


def test_one_value_is_its_own_interval_and_two_values_span_both():
    assert S.Stat.of([5.0]) == S.Stat(5.0, 5.0, 5.0, 1)
    assert S.bootstrap_median_ci([1.0, 3.0]) == (1.0, 3.0)  # resampled medians are 1, 2 or 3


def test_the_bootstrap_interval_is_the_percentiles_of_resampled_medians():
    """Against an independent computation with the same seeded draws, at two levels."""
    x = np.random.default_rng(5).lognormal(size=37)
    for level in (0.95, 0.5):
        idx = np.random.default_rng(0).integers(0, x.size, size=(2000, x.size))
        medians = np.median(x[idx], axis=1)
        tail = 100 * (1 - level) / 2
        expected = tuple(np.percentile(medians, [tail, 100 - tail]))
        assert S.bootstrap_median_ci(x, level=level) == pytest.approx(expected, rel=0, abs=0)
    assert S.Stat.of(x) == S.Stat(float(np.median(x)), *S.bootstrap_median_ci(x, seed=0), 37)  # seed 0, 2000 draws


def test_wilson_refuses_counts_outside_zero_to_n():
    with pytest.raises(ValueError, match="outside"):
        S.wilson_interval(-1, 5)
    with pytest.raises(ValueError, match="outside"):
        S.wilson_interval(6, 5)
    assert S.wilson_interval(0, 5)[0] == 0.0 and S.wilson_interval(5, 5)[1] == 1.0
    assert all(np.isnan(S.wilson_interval(0, n)).all() for n in (0, -1))  # no runs: no rate


def test_an_empty_stat_warns_of_nothing_and_a_stat_is_frozen():
    import dataclasses
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "mean of empty slice": an empty sample is not a statistic
        empty = S.Stat.of([np.nan])
    assert empty.n == 0
    with pytest.raises(dataclasses.FrozenInstanceError):
        empty.n = 3


def test_a_run_without_solved_or_status_is_not_solved():
    f = pd.DataFrame({"solved": pd.array([None, None], dtype="boolean"), "status": pd.array([None, "EXACT_SOLUTION"],
                                                                                          dtype="string")})
    assert S.solved_mask(f).tolist() == [False, True]


def test_interval_text_is_the_one_median_and_interval_cell():
    assert S.interval_text(0.00123, 0.001, 0.0015, 1e3) == "1.23 [1, 1.5]"
    assert S.interval_text(2.0, math.nan, math.nan) == "2"  # a median without an interval (a single measurement)
    assert S.interval_text(math.nan, 1.0, 2.0) == "-"
    assert S.interval_text(None, None, None) == "-"
    # Stat.text is the same cell for a measured median, '-' without values
    stat = S.Stat.of([0.004, 0.005, 0.006], n_boot=200, seed=0)
    assert stat.text(1e3, " ms") == S.interval_text(stat.median, stat.lo, stat.hi, 1e3) + " ms"
    assert S.Stat.of([]).text() == "-"
