"""Episodes tables for the analysis tests: synthetic ones with chosen outcomes and compute times (exactly
EPISODE_COLUMNS, built by the suite's own episodes_frame), and a small real `fluidbench dynamic` folder."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from fluidbench.bench.episodes import episodes_frame
from tests import ROOT

FLUID = "fluidbench.planning.fluid:FluidPlanner"
PLANNERS = {"fluid": FLUID, "fluid_paper": FLUID}
"""Preset -> planner of the synthetic tables (any other preset: og.RRTConnect)."""
SMALL_PROBLEMS = (ROOT / "problems" / "dynamic" / "dynamic-1-001-sliding-wall.toml",
                  ROOT / "problems" / "dynamic" / "dynamic-1-002-closing-walls.toml")
"""Two committed moving-wall scenes: the fluid preset is fast on them (a few seconds for the small folder)."""


def config(preset: str, policy: str, outcomes: Sequence[str], p99: float | Sequence[float] = 0.001,
           period: float = 0.01, speed_scale: float = 1.0, latency: str = "none", ttg: float = 5.0,
           misses: int = 0, ticks: int = 500) -> list[dict]:
    """One configuration's episodes, one per outcome, on queries p000/q, p001/q, ...: compute p99 per episode
    (a number or one per episode, s; the median is half of it, the slowest call 1.5 times it), time to goal
    ttg + 0.1 i s for reached episodes (NaN otherwise), ``misses`` deadline misses and ``ticks`` ticks each."""
    p99s = list(p99) if isinstance(p99, Sequence) else [p99] * len(outcomes)
    rows = []
    for i, (outcome, c) in enumerate(zip(outcomes, p99s)):
        rows.append({
            "suite": "t", "family": "fam", "problem": f"p{i:03d}", "query": "q", "preset": preset,
            "planner": PLANNERS.get(preset, "og.RRTConnect"), "policy": policy,
            "checker": "none" if preset in PLANNERS else "exact", "latency": latency, "period_s": period,
            "max_joint_speed": 1.0, "speed_scale": speed_scale, "seed": 1, "run": 0, "outcome": outcome,
            "success": outcome == "reached", "message": "", "time_to_goal_s": ttg + 0.1 * i if outcome == "reached"
            else math.nan, "sim_time_s": 6.0, "collision_time_s": 0.5 if outcome == "collision" else math.nan,
            "path_length": 3.0, "clearance_min": 0.1, "ticks": ticks, "replans": math.nan if preset in PLANNERS
            else 1, "compute_median_s": c / 2, "compute_p99_s": c, "compute_max_s": 1.5 * c,
            "deadline_misses": misses, "horizon_s": 20.0})
    return rows


def table(*configs: list[dict]) -> pd.DataFrame:
    """The episodes table of the given configurations (the dtypes `fluidbench dynamic` writes)."""
    return episodes_frame([row for rows in configs for row in rows])


def run_small(out: Path) -> Path:
    """`fluidbench dynamic` on SMALL_PROBLEMS: fluid (reactive) and rrtconnect_exact (on-invalid), latency none,
    one run: 4 episodes into out."""
    from fluidbench.cli import main

    assert main(["dynamic", "--problems", *map(str, SMALL_PROBLEMS), "--planners", "fluid,rrtconnect_exact",
                 "--policies", "on-invalid", "--runs", "1", "--latency", "none", "--out", str(out)]) == 0
    return out
