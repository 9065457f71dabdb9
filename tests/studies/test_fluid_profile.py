"""fluidbench.studies.fluid_profile: the parts of a fluid solve add up, and the checker's part is where the checks are."""

from fluidbench.studies.fluid_profile import PARTS, profile_query


def test_parts_of_a_certified_solve(walls):
    out = profile_query(walls, "fluid", "paper", repeats=3, setup_repeats=1)
    assert out["solved"] == 1.0 and out["evals"] > 0 and out["models"] >= 4
    assert out["checks_s"] > 0  # start, goal, hops and every certified step
    assert sum(out[p + "_s"] for p in PARTS) <= out["total_s"] * 1.25  # disjoint parts of each solve (medians)
    assert out["kernel_s"] > out["checks_s"]  # the streamline, not its certification, is the cost


def test_table_report_lists_each_set_once(walls):
    """paper_walls: two walls at the same distance, so one table per joint set (tip and column), each with its
    proved inflation within the cap, and both set-ups timed."""
    from fluidbench.planning.fluid.obstacles import TABLE_K_MAX_RAD
    from fluidbench.studies.fluid_profile import table_report

    report = table_report(walls, repeats=1)
    assert sorted((dim, cells) for dim, cells, _ in report["sets"]) == [(2, 16), (3, 12)]
    assert all(0.0 < k <= TABLE_K_MAX_RAD for _, _, k in report["sets"]) and not report["ray_cast"]
    assert report["setup_table_s"] > 0 and report["setup_newton_s"] > 0
