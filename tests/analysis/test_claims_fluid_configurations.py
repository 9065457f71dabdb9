"""fluidbench.analysis.claims: a fluid preset's resolution variants are its configurations; the claims judge the
strongest one by the baseline's rule and name it beside the baseline (synthetic run tables)."""

import numpy as np
import pandas as pd

from fluidbench.analysis import claims as C

FLUID = "fluidbench.planning.fluid:FluidPlanner"
PLANNERS = {"fluid": FLUID, "fluid@ompl": FLUID, "fluid@0.03": FLUID, "fluid_paper": FLUID,
            "rrtconnect_exact": "og.RRTConnect", "rrtconnect_exact@ompl": "og.RRTConnect"}


def _runs(spec: dict[str, dict], n: int = 10, seed: int = 0) -> pd.DataFrame:
    """spec: preset -> {"time_s": (centre, spread), "valid": runs valid of n, "solved": runs solved of n}."""
    rng = np.random.default_rng(seed)
    rows = []
    for preset, cols in spec.items():
        centre, spread = cols["time_s"]
        for run in range(n):
            rows.append({"suite": "t", "family": "f", "problem": "p", "query": "q", "solvable": True,
                         "preset": preset, "planner": PLANNERS[preset], "run": run, "seed": run + 1,
                         "status": "EXACT_SOLUTION", "solved": run < cols.get("solved", n),
                         "valid": run < cols.get("valid", n), "message": "", "budget_s": 1.0,
                         "strict_resolution_rad": 0.001, "recheck_message": "collision", "checker": "exact",
                         "resolution_rad": 0.1 if "@" in preset else 0.01,
                         "time_s": centre * (1.0 + spread * rng.uniform(-1, 1)), "recheck_s": 0.001,
                         "setup_s": 0.0005, "first_solution_s": np.nan, "smoothness": 100.0})
    frame = pd.DataFrame(rows)
    for col in ("solvable", "solved", "valid"):
        frame[col] = frame[col].astype("boolean")
    return frame


def _row(table: pd.DataFrame, key: str, preset: str = "fluid") -> pd.Series:
    rows = table[(table["key"] == key) & (table["preset"] == preset)]
    assert len(rows) == 1, table[["key", "preset"]]
    return rows.iloc[0]


def test_the_fastest_configuration_not_less_valid_is_judged_and_named():
    runs = _runs({"fluid": {"time_s": (0.004, 0.05)}, "fluid@ompl": {"time_s": (0.001, 0.05)},
                  "rrtconnect_exact": {"time_s": (0.003, 0.05)}, "rrtconnect_exact@ompl": {"time_s": (0.002, 0.05)}})
    table = C.claims_table(runs)
    assert set(table["preset"]) == {"fluid"}  # one row per claim: the variants are configurations, not presets
    row = _row(table, "efficient_first")
    assert row["verdict"] == C.HOLDS  # fluid@ompl (1 ms) against rrtconnect_exact@ompl (2 ms)
    assert row["evidence"].startswith("fluid configuration fluid@ompl")
    assert "baseline rrtconnect_exact@ompl" in row["evidence"] and row["compared"] == "rrtconnect_exact@ompl"
    assert row["headline"].startswith("fluid@ompl: ")
    assert _row(table, "real_time")["evidence"].startswith("fluid configuration fluid@ompl")
    alone = C.claims_table(runs, fluid_presets=["fluid"])  # a preset named explicitly is judged as it is
    assert _row(alone, "efficient_first")["verdict"] == C.FAILS


def test_a_faster_but_less_valid_configuration_is_not_chosen():
    runs = _runs({"fluid": {"time_s": (0.004, 0.05)}, "fluid@ompl": {"time_s": (0.001, 0.05), "valid": 2},
                  "rrtconnect_exact": {"time_s": (0.002, 0.05)}})
    row = _row(C.claims_table(runs), "efficient_first")
    assert row["evidence"].startswith("fluid configuration fluid (") and "fluid@ompl" in row["evidence"]
    assert row["verdict"] == C.FAILS  # fluid's 4 ms against RRTConnect's 2 ms


def test_collision_free_holds_only_if_every_configuration_does():
    runs = _runs({"fluid": {"time_s": (0.004, 0.05)}, "fluid@ompl": {"time_s": (0.001, 0.05), "valid": 9},
                  "rrtconnect_exact": {"time_s": (0.002, 0.05)}})
    row = _row(C.claims_table(runs), "collision_free")
    assert row["verdict"] == C.FAILS
    assert "fluid: " in row["evidence"] and "fluid@ompl: " in row["evidence"]
    assert "fluid@ompl" in row["headline"]


def test_each_fluid_preset_keeps_its_own_configurations():
    runs = _runs({"fluid": {"time_s": (0.004, 0.05)}, "fluid@0.03": {"time_s": (0.003, 0.05)},
                  "fluid_paper": {"time_s": (0.008, 0.05)}, "rrtconnect_exact": {"time_s": (0.002, 0.05)}})
    assert C.fluid_families(C.classify_presets(runs)) == {"fluid": ["fluid", "fluid@0.03"],
                                                          "fluid_paper": ["fluid_paper"]}
    table = C.claims_table(runs)
    assert set(table["preset"]) == {"fluid", "fluid_paper"}
    assert _row(table, "efficient_first", "fluid_paper")["evidence"].startswith("baseline ")  # one configuration
