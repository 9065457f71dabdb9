"""The speed benchmark of issue 3: fluid against RRTConnect on the paper query, as ratios measured in one run.

Both planners run through the same harness (same FCL scene, same timing, same strict re-check), so the ratio of
their median time_s over runs with a valid path is a like-for-like figure; time_s + recheck_s is shown beside it
because the fluid planner checks nothing while it integrates and RRTConnect checks as it goes. The fluid planner's
per-problem work (model building, grid synthesis for boxes, kernel warm-up) is setup_s, reported per problem.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from fluidbench.harness import SuiteConfig, run_suite
from fluidbench.problem import load_problems
from fluidbench.registry import PROJECT_ROOT, resolve_presets
from fluidbench.results import to_frame

SPEED_PROBLEM = PROJECT_ROOT / "problems" / "paper_walls.toml"
SETUP_PROBLEMS = (PROJECT_ROOT / "problems" / "examples" / "box_above.toml",)


def _median_valid(runs: pd.DataFrame, column: str) -> float:
    ok = runs[runs["solved"].fillna(False).astype(bool) & runs["valid"].fillna(False).astype(bool)]
    return float(ok[column].median()) if len(ok) else float("nan")


def speed_table(runs: int = 20, seed: int = 1, budget_s: float = 1.0, query: str = "paper",
                presets: Sequence[str] = ("fluid", "rrtconnect")) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Medians per preset on the paper query and the ratios to RRTConnect; and fluid's setup_s per problem."""
    problem = load_problems([SPEED_PROBLEM])[0]
    problem = dataclasses.replace(problem, queries=(problem.query(query),))
    config = SuiteConfig(runs=runs, budget_s=budget_s, seed=seed, suite="bench")
    table = to_frame(run_suite([problem], resolve_presets(list(presets)), config))
    table["total_s"] = table["time_s"] + table["recheck_s"]
    rows = []
    baseline = {col: _median_valid(table[table["preset"] == "rrtconnect"], col) for col in ("time_s", "total_s")}
    for preset, group in table.groupby("preset", sort=False):
        time_s, total_s = _median_valid(group, "time_s"), _median_valid(group, "total_s")
        rows.append({
            "preset": preset, "runs": len(group),
            "valid": int((group["solved"].fillna(False) & group["valid"].fillna(False)).sum()),
            "time_us_median": time_s * 1e6, "speedup_vs_rrtconnect": baseline["time_s"] / time_s,
            "time_plus_recheck_us_median": total_s * 1e6,
            "speedup_with_recheck": baseline["total_s"] / total_s,
            "setup_s": float(group["setup_s"].median()),
        })
    setup = []
    for extra in load_problems(list(SETUP_PROBLEMS)):
        extra = dataclasses.replace(extra, queries=extra.queries[:1])
        rows_extra = to_frame(run_suite([extra], resolve_presets(["fluid"]),
                                        SuiteConfig(runs=1, budget_s=budget_s, seed=seed, suite="bench")))
        setup.append({"problem": extra.name, "obstacles": len(extra.obstacles),
                      "fluid_setup_s": float(rows_extra["setup_s"].iloc[0])})
    return pd.DataFrame(rows), pd.DataFrame(setup)


def render(speed: pd.DataFrame, setup: pd.DataFrame) -> str:
    """Both tables as markdown."""
    return (speed.to_markdown(index=False, floatfmt=".4g") + "\n\nfluid per-problem setup (model synthesis, warm-up):\n\n"
            + setup.to_markdown(index=False, floatfmt=".3g"))


def write_bench(out: Path | None, speed: pd.DataFrame, setup: pd.DataFrame) -> None:
    """Keep the tables beside a result folder (CSV)."""
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        speed.to_csv(out / "speed.csv", index=False)
        setup.to_csv(out / "setup.csv", index=False)
