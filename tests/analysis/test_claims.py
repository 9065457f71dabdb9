"""fluidbench.analysis.claims: verdict logic on synthetic run tables (separated vs overlapping intervals, missing inputs)."""

import numpy as np
import pandas as pd
import pytest

from fluidbench.analysis import claims as C

PLANNERS = {"fluid": "fluidbench.planning.fluid:FluidPlanner", "rrtconnect": "og.RRTConnect", "rrtstar": "og.RRTstar",
            "prm": "og.PRM", "rrtconnect_exact": "og.RRTConnect", "rrtconnect_x@ompl": "og.RRTConnect",
            "rrtconnect_dead": "og.RRTConnect", "rrt_a": "og.RRTConnect", "rrt_b": "og.RRTConnect"}


def _runs(spec, n=10, seed=0, problems=(("p", "q"),)):
    """spec: preset -> dict of column -> (centre, spread) or a scalar; times in s."""
    rng = np.random.default_rng(seed)
    rows = []
    for problem, query in problems:
        for preset, cols in spec.items():
            for run in range(n):
                row = {"suite": "t", "family": "f", "problem": problem, "query": query, "solvable": True,
                       "preset": preset, "planner": PLANNERS[preset], "run": run, "seed": run + 1,
                       "status": "EXACT_SOLUTION", "solved": True, "valid": True, "message": "",
                       "budget_s": 1.0, "strict_resolution_rad": 0.001, "recheck_message": "",
                       "time_s": 0.005, "recheck_s": 0.001, "setup_s": 0.0005, "first_solution_s": np.nan,
                       "smoothness": 100.0}
                for col, value in cols.items():
                    if isinstance(value, tuple):
                        centre, spread = value
                        row[col] = centre * (1.0 + spread * rng.uniform(-1, 1))
                    else:
                        row[col] = value
                rows.append(row)
    frame = pd.DataFrame(rows)
    for col in ("solvable", "solved", "valid"):
        frame[col] = frame[col].astype("boolean")
    return frame


def _verdict(table, key, preset="fluid"):
    row = table[(table["key"] == key) & (table["preset"] == preset)]
    assert len(row) == 1, table[["key", "preset"]]
    return row.iloc[0]["verdict"]


def test_compare_needs_separated_intervals_and_enough_runs():
    a, b = C.Stat(1.0, 0.9, 1.1, 10), C.Stat(2.0, 1.8, 2.2, 10)
    assert C.compare(a, b) == "lower" and C.compare(b, a) == "higher"
    assert C.compare(a, C.Stat(1.2, 1.05, 1.3, 10)) == "same"  # overlapping intervals: no difference
    assert C.compare(C.Stat(1.0, 1.0, 1.0, 4), b) == "few"


def test_separated_faster_and_smoother_holds():
    runs = _runs({"fluid": {"time_s": (0.001, 0.1), "recheck_s": (0.0005, 0.1), "smoothness": (10.0, 0.1)},
                  "rrtconnect": {"time_s": (0.02, 0.1), "recheck_s": (0.0005, 0.1), "smoothness": (500.0, 0.1)},
                  "rrtstar": {"time_s": 1.0, "first_solution_s": (0.05, 0.1), "smoothness": (300.0, 0.1)}})
    table = C.claims_table(runs)
    assert _verdict(table, "efficient_first") == C.HOLDS
    assert _verdict(table, "efficient_anytime") == C.HOLDS  # fluid time_s vs RRT*'s first_solution_s
    assert _verdict(table, "smooth_first") == C.HOLDS
    assert _verdict(table, "smooth_anytime") == C.HOLDS
    assert _verdict(table, "collision_free") == C.HOLDS
    assert _verdict(table, "real_time") == C.HOLDS  # ~1.5 ms with the re-check
    assert _verdict(table, "scaling") == C.NOT_MEASURED  # no scaling run given
    assert "no scaling run" in table.loc[table["key"] == "scaling", "evidence"].iloc[0]


def test_overlapping_intervals_do_not_count():
    same = {"time_s": (0.01, 0.5), "smoothness": (100.0, 0.5)}
    runs = _runs({"fluid": dict(same), "rrtconnect": dict(same)}, seed=3)
    table = C.claims_table(runs)
    assert _verdict(table, "efficient_first") == C.FAILS  # never faster: no separated interval
    assert "indistinguishable on 1" in table.loc[table["key"] == "efficient_first", "evidence"].iloc[0]
    assert _verdict(table, "smooth_first") == C.FAILS


def test_faster_only_without_the_recheck_is_a_caveat():
    runs = _runs({"fluid": {"time_s": (0.001, 0.05), "recheck_s": (0.05, 0.05)},
                  "rrtconnect": {"time_s": (0.01, 0.05), "recheck_s": (0.001, 0.05)}})
    table = C.claims_table(runs)
    assert _verdict(table, "efficient_first") == C.CAVEATS
    # real time: 1 ms plan passes, 51 ms verified does not: caveat, not a pass
    assert _verdict(table, "real_time") == C.CAVEATS


def test_missing_inputs_are_not_measured():
    runs = _runs({"fluid": {}, "rrtconnect": {}})  # no anytime planner
    table = C.claims_table(runs)
    assert _verdict(table, "smooth_anytime") == C.NOT_MEASURED
    assert _verdict(table, "efficient_anytime") == C.NOT_MEASURED
    assert "no anytime" in table.loc[table["key"] == "efficient_anytime", "evidence"].iloc[0]
    few = C.claims_table(_runs({"fluid": {"time_s": (0.001, 0.1)}, "rrtconnect": {"time_s": (0.1, 0.1)}}, n=3))
    assert _verdict(few, "efficient_first") == "inconclusive (n = 3)"  # 3 runs per side < MIN_EVIDENCE
    none = C.claims_table(_runs({"rrtconnect": {}}))
    assert set(none["verdict"]) == {C.NOT_MEASURED} and set(none["preset"]) == {"-"}


def test_collision_and_unsolved_runs():
    runs = _runs({"fluid": {}, "rrtconnect": {}})
    bad = runs.index[(runs["preset"] == "fluid")][0]
    runs.loc[bad, "valid"] = False
    runs.loc[bad, "recheck_message"] = "collision on segment 3 at the strict resolution"
    assert _verdict(C.claims_table(runs), "collision_free") == C.FAILS
    runs = _runs({"fluid": {}, "rrtconnect": {}})
    miss = runs.index[(runs["preset"] == "fluid")][:2]
    runs.loc[miss, ["solved", "valid", "status", "message"]] = [False, pd.NA, "INFEASIBLE", "model not applicable"]
    table = C.claims_table(runs)
    assert _verdict(table, "collision_free") == C.CAVEATS
    assert "8/10 runs solved" in table.loc[table["key"] == "collision_free", "evidence"].iloc[0]


def test_a_query_without_a_fluid_path_counts_against_it():
    two = (("p", "a"), ("p", "b"))
    runs = _runs({"fluid": {"time_s": (0.001, 0.1)}, "rrtconnect": {"time_s": (0.01, 0.1)}}, problems=two)
    lost = (runs["preset"] == "fluid") & (runs["query"] == "b")
    runs.loc[lost, ["solved", "valid", "status"]] = [False, pd.NA, "INFEASIBLE"]
    table = C.claims_table(runs)
    assert _verdict(table, "efficient_first") == C.FAILS  # 1 win, 1 loss (no fluid path)
    assert _verdict(table, "real_time") == C.FAILS  # 1 query passes, 1 has no valid path


def test_real_time_threshold():
    slow = _runs({"fluid": {"time_s": (0.05, 0.1)}, "rrtconnect": {}})
    assert _verdict(C.claims_table(slow), "real_time") == C.FAILS
    assert _verdict(C.claims_table(slow, real_time_s=1.0), "real_time") == C.HOLDS


def _scaling_table(slope_eval, slope_query, eval_ci=0.05, query_ci=0.05):
    counts = [1, 2, 4, 8]
    rows = []
    for preset, planner in (("fluid", "fluidbench.planning.fluid:FluidPlanner"), ("rrtconnect", "og.RRTConnect")):
        for n in counts:
            rows.append({"preset": preset, "planner": planner, "obstacles": n, "runs": 10, "solved": 10,
                         "success_rate": 1.0, "models_median": 2.0 * n, "field_evals_median": 700.0,
                         "eval_s_median": 1e-6 * n ** slope_eval if preset == "fluid" else np.nan,
                         "time_s_median": 1e-3 * n ** slope_query,
                         "eval_s_slope": slope_eval if preset == "fluid" else np.nan,
                         "eval_s_slope_lo": slope_eval - eval_ci, "eval_s_slope_hi": slope_eval + eval_ci,
                         **({"time_s_slope": slope_query, "time_s_slope_lo": slope_query - query_ci,
                             "time_s_slope_hi": slope_query + query_ci} if preset == "fluid" else
                            {"time_s_slope": 0.4, "time_s_slope_lo": 0.3, "time_s_slope_hi": 0.5})})
    return pd.DataFrame(rows)


@pytest.mark.parametrize("eval_slope,query_slope,expected", [
    (1.0, 1.0, C.HOLDS), (0.8, 1.0, C.HOLDS), (1.5, 1.0, C.FAILS), (1.0, 1.6, C.FAILS), (0.5, 0.6, C.CAVEATS),
    (1.0, float("nan"), C.CAVEATS)])
def test_scaling_verdicts(eval_slope, query_slope, expected):
    runs = _runs({"fluid": {}, "rrtconnect": {}})
    table = C.claims_table(runs, scaling=_scaling_table(eval_slope, query_slope))
    assert _verdict(table, "scaling") == expected
    evidence = table.loc[table["key"] == "scaling", "evidence"].iloc[0]
    assert f"slope {eval_slope:.2f}" in evidence and "rrtconnect per query" in evidence


def test_scaling_without_the_preset_is_not_measured():
    scaling = _scaling_table(1.0, 1.0)
    scaling = scaling[scaling["preset"] != "fluid"]
    table = C.claims_table(_runs({"fluid": {}, "rrtconnect": {}}), scaling=scaling)
    assert _verdict(table, "scaling") == C.NOT_MEASURED


def test_render_and_write(tmp_path):
    runs = _runs({"fluid": {"time_s": (0.001, 0.1)}, "rrtconnect": {"time_s": (0.01, 0.1)}})
    table = C.claims_table(runs)
    md = C.render_claims(table, "md")
    assert md.startswith("| claim | preset | verdict | evidence |") and "**holds**" in md and "Rule:" in md
    assert len(table) == len(C.CLAIMS)
    assert r"\toprule" in C.render_claims(table, "latex")
    assert C.render_claims(table, "csv").splitlines()[0].startswith("claim,preset,verdict")
    with pytest.raises(ValueError):
        C.render_claims(table, "html")
    runs.to_parquet(tmp_path / "runs.parquet")
    text = C.write_claims(tmp_path)
    assert text == md and (tmp_path / "claims.md").is_file() and (tmp_path / "claims.csv").is_file()
    # deterministic: the same input gives the same table
    pd.testing.assert_frame_equal(C.claims_table(tmp_path), table)


def test_compare_needs_an_effect_and_is_symmetric():
    a = C.Stat(1.0, 0.99, 1.01, 10)
    near = C.Stat(1.05, 1.04, 1.06, 10)  # separated intervals, 5 % apart: no difference
    far = C.Stat(1.2, 1.15, 1.25, 10)
    assert C.compare(a, near) == "same" and C.compare(near, a) == "same"
    assert C.compare(a, far) == "lower" and C.compare(far, a) == "higher"
    assert C.compare(a, C.Stat(1.1, 1.09, 1.11, 10)) == "lower"  # exactly MIN_RATIO counts
    straight = C.Stat(8e-12, 7e-12, 9e-12, 10)
    almost = C.Stat(0.11, 0.10, 0.12, 10)
    assert C.compare(straight, almost, floor=C.SMOOTHNESS_FLOOR) == "same"
    assert C.compare(straight, almost) == "lower"  # without the floor: 0.11 is "rougher"


def test_compare_at_its_boundaries():
    """Each rule at its edge: min_runs values on a side are enough and one fewer is not, on either side; touching
    intervals are not separated; a ratio of exactly min_ratio and a difference of exactly the floor, both ways."""
    a, b = C.Stat(1.0, 0.9, 1.1, 5), C.Stat(2.0, 1.8, 2.2, 5)
    assert C.compare(a, b) == "lower" and C.compare(b, a) == "higher"  # 5 = MIN_RUNS values each
    few = C.Stat(2.0, 1.8, 2.2, 4)
    assert C.compare(a, few) == "few" and C.compare(few, a) == "few"
    touching = C.Stat(2.0, 1.1, 2.2, 10)  # its lower bound is a's upper bound
    assert C.compare(a, touching) == "same" and C.compare(touching, a) == "same"
    ratio = C.Stat(1.1, 1.09, 1.11, 10)  # exactly MIN_RATIO x a.median = 1.0
    assert C.compare(C.Stat(1.0, 0.99, 1.01, 10), ratio) == "lower"
    assert C.compare(ratio, C.Stat(1.0, 0.99, 1.01, 10)) == "higher"
    # with a floor of 1 (smoothness): separated, 2x apart, but 0.9 and 1.0 apart are no difference; 1.1 is
    small, large = C.Stat(0.9, 0.85, 0.95, 10), C.Stat(1.8, 1.7, 1.9, 10)
    assert C.compare(small, large, floor=1.0) == "same" and C.compare(large, small, floor=1.0) == "same"
    at_floor = C.Stat(1.5, 1.4, 1.6, 10)
    assert C.compare(C.Stat(0.5, 0.45, 0.55, 10), at_floor, floor=1.0) == "same"
    assert C.compare(C.Stat(0.5, 0.45, 0.55, 10), C.Stat(1.6, 1.5, 1.7, 10), floor=1.0) == "lower"


def test_free_space_straight_lines_are_equally_smooth():
    runs = _runs({"fluid": {"smoothness": (0.11, 0.1)}, "rrtconnect": {"smoothness": (8e-12, 0.1)}})
    assert _verdict(C.claims_table(runs), "smooth_first") == C.FAILS  # never smoother ...
    evidence = C.claims_table(runs).set_index("key").loc["smooth_first", "evidence"]
    assert "indistinguishable on 1" in evidence and "rougher" not in evidence  # ... but not rougher either


def test_the_strongest_baseline_is_the_fastest_not_less_valid():
    runs = _runs({"fluid": {"time_s": (0.003, 0.05)}, "rrtconnect": {"time_s": (0.01, 0.05)},
                  "rrtconnect_exact": {"time_s": (0.0007, 0.05)}, "rrtconnect_x@ompl": {"time_s": (0.0002, 0.05)},
                  "rrtconnect_dead": {"time_s": (1e-5, 0.05)}})
    coarse = runs.index[runs["preset"] == "rrtconnect_x@ompl"]
    runs.loc[coarse[:6], "valid"] = False  # faster, but 6/10 paths fail the strict re-check: separated from 10/10
    dead = runs["preset"] == "rrtconnect_dead"
    runs.loc[dead, ["solved", "valid", "status"]] = [False, pd.NA, "TIMEOUT"]  # fastest, solved nothing
    table = C.claims_table(runs).set_index("key")
    assert table.loc["efficient_first", "verdict"] == C.FAILS  # 3 ms vs 0.7 ms: slower
    assert table.loc["efficient_first", "compared"] == "rrtconnect_exact"
    evidence = table.loc["efficient_first", "evidence"]
    assert evidence.startswith("baseline rrtconnect_exact") and "rrtconnect_x@ompl" in evidence
    assert "(less valid or incomplete)" in evidence and "slower" in evidence
    # one invalid path (9/10 against 10/10) is no separated difference: the coarse configuration is the baseline,
    # as it is with all valid, so one run more or less does not move the baseline
    for invalid in (1, 0):
        runs.loc[coarse, "valid"] = [i >= invalid for i in range(len(coarse))]
        table = C.claims_table(runs).set_index("key")
        assert table.loc["efficient_first", "compared"] == "rrtconnect_x@ompl"
        assert f"valid {10 - invalid}/10" in table.loc["efficient_first", "evidence"]


def _shape(runs, preset, n, valid, query=None):
    """Keep the first n runs of preset (on query, if given) and mark all but the first `valid` of them invalid."""
    mine = runs.index[(runs["preset"] == preset) & ((runs["query"] == query) if query else True)]
    runs = runs.drop(mine[n:])
    runs.loc[mine[valid:n], "valid"] = False
    return runs


def _others(evidence):
    return evidence.split("; others: ")[1].split(" | ")[0].split("; vs ")[0]


def test_the_baseline_evidence_names_every_other_candidate_by_score():
    runs = _runs({"fluid": {"time_s": 0.003}, "rrtconnect": {"time_s": 0.01}, "rrtconnect_exact": {"time_s": 0.0007},
                  "rrtconnect_x@ompl": {"time_s": 0.0002}, "prm": {"time_s": 0.02}})
    runs = _shape(_shape(runs, "rrtconnect_x@ompl", 10, 4), "prm", 10, 9)  # 4/10: separated; 9/10: not
    evidence = C.claims_table(runs).set_index("key").loc["efficient_first", "evidence"]
    assert evidence.startswith("baseline rrtconnect_exact ")
    assert "the best of 3 configurations not less valid than fluid (10/10)" in evidence
    # ascending score (rate order would put prm before rrtconnect, name order rrtconnect first); the baseline is
    # not among them; only the separated-less-valid one is marked
    assert _others(evidence) == (f"rrtconnect_x@ompl {C._fmt(0.0002)} (less valid or incomplete), "
                                 f"rrtconnect {C._fmt(0.01)}, prm {C._fmt(0.02)}")


def test_equal_scores_go_to_the_first_name_whatever_the_valid_counts():
    runs = _shape(_runs({"fluid": {"time_s": 0.003}, "rrt_a": {"time_s": 0.001}, "rrt_b": {"time_s": 0.001}}),
                  "rrt_b", 10, 9)
    assert C.claims_table(runs).set_index("key").loc["efficient_first", "compared"] == "rrt_a"
    runs = _shape(_runs({"fluid": {"time_s": 0.003}, "rrt_a": {"time_s": 0.001}, "rrt_b": {"time_s": 0.001}}),
                  "rrt_a", 10, 9)
    assert C.claims_table(runs).set_index("key").loc["efficient_first", "compared"] == "rrt_a"


def test_without_an_eligible_candidate_the_most_valid_one_is_the_baseline():
    """Every candidate separated-less-valid than fluid's 30/30 (Wilson lower bound 0.886): the highest valid rate
    wins (not the most valid runs, the fewest invalid ones or the most runs), and one that solved nothing is never
    listed."""
    runs = _runs({"fluid": {"time_s": 0.003}, "rrtconnect": {"time_s": 0.005}, "rrtconnect_exact": {"time_s": 0.01},
                  "rrtconnect_x@ompl": {"time_s": 0.001}, "rrtconnect_dead": {"time_s": 1e-5}}, n=40)
    runs = _shape(runs, "fluid", 30, 30)
    runs = _shape(runs, "rrtconnect", 20, 12)  # 0.60 [0.39, 0.78]: the most valid; neither fastest nor slowest
    runs = _shape(runs, "rrtconnect_exact", 5, 2)  # 0.40, the fewest invalid runs
    runs = _shape(runs, "rrtconnect_x@ompl", 40, 14)  # 0.35, the most valid runs and the most runs
    dead = runs["preset"] == "rrtconnect_dead"
    runs.loc[dead, ["solved", "valid", "status"]] = [False, pd.NA, "TIMEOUT"]
    table = C.claims_table(runs).set_index("key")
    assert table.loc["efficient_first", "compared"] == "rrtconnect"
    evidence = table.loc["efficient_first", "evidence"]
    assert ("no configuration is as valid as fluid (30/30) with a value on all 1 queries: the most valid one "
            "(1 queries with a value)") in evidence
    assert _others(evidence) == (f"rrtconnect_x@ompl {C._fmt(0.001)} (less valid or incomplete), "
                                 f"rrtconnect_exact {C._fmt(0.01)} (less valid or incomplete)")


def test_without_an_eligible_candidate_ties_go_to_more_queries_then_the_faster_then_the_name():
    two = (("p", "q"), ("p", "q2"))
    spec = {"fluid": {"time_s": 0.003}, "rrt_a": {"time_s": 0.001}, "rrt_b": {"time_s": 0.002}}
    # the same rate 0.2, rrt_b with values on both queries (and fewer runs), rrt_a on one only
    runs = _runs(spec, n=20, problems=two)
    runs = _shape(_shape(runs, "rrt_a", 20, 8, "q"), "rrt_a", 20, 0, "q2")
    runs = _shape(_shape(runs, "rrt_b", 10, 2, "q"), "rrt_b", 10, 2, "q2")
    assert C.claims_table(runs).set_index("key").loc["efficient_first", "compared"] == "rrt_b"
    # the same rate and queries: the faster (rrt_b), whichever comes first by name
    runs = _runs({"fluid": {"time_s": 0.003}, "rrt_a": {"time_s": 0.002}, "rrt_b": {"time_s": 0.001}}, n=20)
    runs = _shape(_shape(runs, "rrt_a", 10, 2), "rrt_b", 20, 4)
    assert C.claims_table(runs).set_index("key").loc["efficient_first", "compared"] == "rrt_b"
    # the same rate, queries and score: the first name, not the fewer valid runs
    runs = _runs({"fluid": {"time_s": 0.003}, "rrt_a": {"time_s": 0.001}, "rrt_b": {"time_s": 0.001}}, n=20)
    runs = _shape(_shape(runs, "rrt_a", 20, 4), "rrt_b", 10, 2)
    assert C.claims_table(runs).set_index("key").loc["efficient_first", "compared"] == "rrt_a"


def test_a_baseline_is_immutable():
    import dataclasses

    with pytest.raises(dataclasses.FrozenInstanceError):
        C.Baseline("rrtconnect", "note").preset = "prm"


def test_less_valid_means_separated_wilson_intervals():
    assert C._less_valid((4, 10), (10, 10)) and not C._less_valid((5, 10), (10, 10))  # Wilson lower of 10/10: 0.72
    assert not C._less_valid((29, 30), (30, 30)) and not C._less_valid((30, 30), (29, 30))
    assert C._less_valid((80, 90), (90, 90)) and not C._less_valid((85, 90), (90, 90))  # ~5 % over 90 runs
    assert not C._less_valid((10, 10), (4, 10))  # never "less valid" for being more valid


def test_setup_is_counted():
    runs = _runs({"fluid": {"time_s": (0.001, 0.05), "setup_s": (0.010, 0.05)},
                  "rrtconnect": {"time_s": (0.005, 0.05), "setup_s": (0.0005, 0.05)}})
    table = C.claims_table(runs).set_index("key")
    assert table.loc["efficient_first", "verdict"] == C.HOLDS  # 1 ms vs 5 ms
    assert table.loc["efficient_first_setup10", "verdict"] == C.HOLDS  # 2 ms vs 5.05 ms
    assert table.loc["efficient_first_setup1", "verdict"] == C.FAILS  # 11 ms vs 5.5 ms
    assert "time_s + setup_s" in table.loc["efficient_first_setup1", "evidence"]


def test_real_time_rests_on_medians_not_on_the_slowest_run():
    runs = _runs({"fluid": {"time_s": (0.002, 0.05)}, "rrtconnect": {}})
    runs.loc[runs.index[runs["preset"] == "fluid"][0], "time_s"] = 0.050  # one slow run
    table = C.claims_table(runs).set_index("key")
    assert table.loc["real_time", "verdict"] == C.HOLDS
    assert "1 valid runs above 10 ms" in table.loc["real_time", "evidence"]
    heavy = _runs({"fluid": {"time_s": (0.002, 0.05), "setup_s": (0.02, 0.05)}, "rrtconnect": {}})
    assert C.claims_table(heavy).set_index("key").loc["real_time", "verdict"] == C.CAVEATS  # not with setup


def test_identical_inputs_give_identical_verdicts():
    spec = {"fluid": {"time_s": (0.002, 0.3)}, "rrtconnect": {"time_s": (0.0021, 0.3)}}
    first = C.claims_table(_runs(spec, seed=1))["verdict"].tolist()
    # the same population drawn again: a near-tie stays a near-tie (the 10 % effect size rule)
    for seed in range(2, 8):
        assert C.claims_table(_runs(spec, seed=seed))["verdict"].tolist() == first


@pytest.mark.parametrize("tail_query,tail_eval,expected", [
    ((1.48, 1.3, 1.7), (0.9, 0.8, 1.0), C.FAILS), ((0.98, 0.9, 1.06), (0.9, 0.85, 0.95), C.HOLDS),
    ((0.6, 0.5, 0.7), (0.6, 0.5, 0.7), C.CAVEATS)])
def test_scaling_looks_at_the_tail(tail_query, tail_eval, expected):
    scaling = _scaling_table(0.5, 0.6)  # sub-linear over all N
    for metric, (s, lo, hi) in (("time_s", tail_query), ("eval_s", tail_eval)):
        scaling[f"{metric}_tail_slope"], scaling[f"{metric}_tail_slope_lo"] = s, lo
        scaling[f"{metric}_tail_slope_hi"] = hi
    table = C.claims_table(_runs({"fluid": {}, "rrtconnect": {}}), scaling=scaling)
    assert _verdict(table, "scaling") == expected


def test_compare_verdicts_and_the_cli(tmp_path, capsys):
    from fluidbench.cli import main

    fast = _runs({"fluid": {"time_s": (0.001, 0.1)}, "rrtconnect": {"time_s": (0.01, 0.1)}})
    slow = _runs({"fluid": {"time_s": (0.1, 0.1)}, "rrtconnect": {"time_s": (0.01, 0.1)}})
    both = C.compare_verdicts(C.claims_table(fast), C.claims_table(fast))
    assert both["same"].all() and list(both["claim"]) == list(C.claims_table(fast)["claim"])
    differ = C.compare_verdicts(C.claims_table(fast), C.claims_table(slow))
    row = differ[differ["claim"] == C.CLAIMS["efficient_first"][0]].iloc[0]
    assert (row["verdict_first"], row["verdict_second"], row["same"]) == (C.HOLDS, C.FAILS, False)
    for name, runs in (("a", fast), ("b", fast), ("c", slow)):
        (tmp_path / name).mkdir()
        runs.to_parquet(tmp_path / name / "runs.parquet")
    assert main(["claims", str(tmp_path / "a"), "--compare", str(tmp_path / "b")]) == 0
    assert f"{len(C.CLAIMS)} of {len(C.CLAIMS)} verdicts identical" in capsys.readouterr().out
    assert main(["claims", str(tmp_path / "a"), "--compare", str(tmp_path / "c")]) == 1
    assert "differ" in capsys.readouterr().out


def test_a_result_folder_from_the_flat_layout_is_still_read_as_fluid():
    runs = _runs({"fluid": {}, "rrtconnect": {}}, n=2)
    runs.loc[runs["preset"] == "fluid", "planner"] = "fluidbench.fluid:FluidPlanner"  # the column before 2026-12-15
    assert C.classify_presets(runs) == {"fluid": "subject", "rrtconnect": "first"}


@pytest.mark.parametrize("n, expected", [(10, C.HOLDS), (9, "inconclusive (n = 9)"), (2, "inconclusive (n = 2)")])
def test_every_per_query_claim_needs_the_minimum_of_runs(n, expected):
    runs = _runs({"fluid": {"time_s": (0.001, 0.1), "recheck_s": (0.0005, 0.1), "smoothness": (10.0, 0.1)},
                  "rrtconnect": {"time_s": (0.02, 0.1), "recheck_s": (0.0005, 0.1), "smoothness": (500.0, 0.1)}}, n=n)
    table = C.claims_table(runs)
    for key in ("collision_free", "efficient_first", "efficient_first_setup10", "smooth_first", "real_time"):
        assert _verdict(table, key) == expected, key
    if C.MIN_RUNS <= n < C.MIN_EVIDENCE:  # enough values to compare, too few runs for a verdict
        evidence = table.loc[table["key"] == "efficient_first", "evidence"].iloc[0]
        assert "on these numbers alone the verdict would read 'holds'" in evidence


def test_the_baselines_runs_count_as_evidence_too():
    runs = _runs({"fluid": {"time_s": (0.001, 0.1)}, "rrtconnect": {"time_s": (0.02, 0.1)}}, n=12)
    short = runs[~((runs["preset"] == "rrtconnect") & (runs["run"] >= 8))]  # 8 baseline runs left
    table = C.claims_table(short)
    assert _verdict(table, "efficient_first") == "inconclusive (n = 8)"
    assert _verdict(table, "collision_free") == C.HOLDS  # judged on the fluid preset's 12 runs alone
    assert _verdict(C.claims_table(short, min_evidence=8), "efficient_first") == C.HOLDS


def test_scaling_needs_the_minimum_of_runs_per_obstacle_count():
    runs = _runs({"fluid": {}, "rrtconnect": {}})
    scaling = _scaling_table(1.0, 1.0)
    scaling.loc[(scaling["preset"] == "fluid") & (scaling["obstacles"] == 4), "runs"] = 3
    assert _verdict(C.claims_table(runs, scaling=scaling), "scaling") == "inconclusive (n = 3)"


def test_the_rules_have_one_source():
    text = C.rules_markdown()
    assert text.splitlines()[0].startswith("- **evidence**: a verdict needs at least 10 runs")
    for key, (claim, _) in C.CLAIMS.items():
        assert f"- **{claim}**: {C.RULES[key]}." in text
    rendered = C.render_claims(C.claims_table(_runs({"fluid": {}, "rrtconnect": {}})))
    assert f"- **evidence**: {C.EVIDENCE_RULE}." in rendered


def test_the_summary_format_has_one_row_per_claim_with_verdict_and_headline():
    runs = _runs({"fluid": {"time_s": (0.001, 0.1), "recheck_s": (0.0005, 0.1), "smoothness": (10.0, 0.1)},
                  "rrtconnect": {"time_s": (0.02, 0.1), "recheck_s": (0.0005, 0.1), "smoothness": (500.0, 0.1)}})
    table = C.claims_table(runs)
    text = C.render_claims(table, "summary")
    lines = text.splitlines()
    assert lines[0] == "| claim of the paper | `fluid` | judged against |" and len(lines) == 2 + len(C.CLAIMS)
    efficient = next(line for line in lines if line.startswith("| computationally efficient: vs first-solution "
                                                               "planners (planning time)"))
    ratio = 0.02 / 0.001
    assert f"**holds**: {ratio:.2g}x faster on 1/1 query" in efficient and efficient.endswith("| rrtconnect |")
    assert "**holds**: 10/10 solved paths valid, 10/10 runs solved" in text
    assert table["headline"].notna().all()


def test_the_comparison_claims_are_generated_from_metric_rival_and_setup_share():
    generated = [c for c in C.CLAIM_REGISTRY if c.metric is not None]
    assert [(c.metric, c.rival, c.setup_share) for c in generated] == [
        ("smoothness", "first", None), ("smoothness", "anytime", None),
        *(("time_s", rival, share) for rival in ("first", "anytime") for share in (None, 10, 1))]
    assert [c.key for c in generated] == ["smooth_first", "smooth_anytime", "efficient_first",
                                          "efficient_first_setup10", "efficient_first_setup1", "efficient_anytime",
                                          "efficient_anytime_setup10", "efficient_anytime_setup1"]
    claim = C.comparison_claim("time_s", "anytime", 10)
    assert claim.claim == "computationally efficient: vs anytime planners, setup shared by 10 queries"
    assert claim.rule == "as above, + setup_s / 10 on both sides"
    assert C.comparison_claim("time_s", "first", 1).rule.startswith("time_s + setup_s of valid runs, on both sides, ")
    assert C.CLAIMS == {c.key: (c.claim, c.paper) for c in C.CLAIM_REGISTRY}
    assert C.RULES == {c.key: c.rule for c in C.CLAIM_REGISTRY}
    table = C.claims_table(_runs({"fluid": {}, "rrtconnect": {}, "rrtstar": {"first_solution_s": (0.05, 0.1)}}))
    assert list(table["key"]) == [c.key for c in C.CLAIM_REGISTRY]
    assert list(table["rule"]) == [c.rule for c in C.CLAIM_REGISTRY]


def test_the_evidence_of_a_comparison_is_also_given_per_difficulty_tier():
    queries = (("p", "q1"), ("p", "q2"), ("p", "q3"))
    runs = _runs({"fluid": {"time_s": (0.001, 0.05)}, "rrtconnect": {"time_s": (0.01, 0.05)}}, problems=queries)
    runs["tier"] = runs["query"].map({"q1": "easy", "q2": "hard", "q3": "hard"})
    row = C.claims_table(runs)
    evidence = row.loc[row["key"] == "efficient_first", "evidence"].iloc[0]
    assert "by tier: easy: vs rrtconnect: faster on 1 of 1 queries / hard: vs rrtconnect: faster on 2 of 2 queries" \
        in evidence
    smooth = row.loc[row["key"] == "smooth_first", "evidence"].iloc[0]
    assert "by tier: easy: vs rrtconnect: " in smooth and " / hard: " in smooth
    untiered = C.claims_table(runs.drop(columns="tier"))
    assert "by tier" not in untiered.loc[untiered["key"] == "efficient_first", "evidence"].iloc[0]
