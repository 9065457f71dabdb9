"""``fluidbench resolution``: motion-check resolution as a measured choice (docs/design.md, "Strongest baselines").

A coarser motion resolution makes a sampling planner faster (fewer checks per edge) but lets edges clip obstacles
between checked states. This study runs OMPL presets at several resolutions (0.01 and 0.03 rad and OMPL's own
default, 1 % of the space's extent: 0.109 rad on [-pi, pi]^3) as resolution variants ``NAME@RES`` through the normal
harness (same isolation, timing and strict FCL re-check at the *problem's* strict resolution, whatever the planner
used), and tabulates per configuration the strict-re-check valid rate with its Wilson interval, the median time and
checks. The strongest *valid* configuration is the fastest one whose valid rate is the highest measured: the
configuration a skilled user would pick, and what the claims' strongest baseline ranges over.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from fluidbench.analysis.render import render_table
from fluidbench.analysis.stats import wilson_interval
from fluidbench.bench.jobs import SuiteConfig
from fluidbench.bench.suite import SuiteRun
from fluidbench.planning.registry import OMPL_DEFAULT_RESOLUTION, Preset
from fluidbench.world.problem import Problem

DEFAULT_RESOLUTIONS: tuple[float | str, ...] = (0.01, 0.03, OMPL_DEFAULT_RESOLUTION)
DEFAULT_PRESETS = ("rrtconnect", "rrtconnect_exact", "prm", "prm_exact")

__all__ = ["DEFAULT_PRESETS", "DEFAULT_RESOLUTIONS", "resolution_table", "run_resolution", "render_resolution"]


def variants(presets: Sequence[Preset], resolutions: Sequence[float | str]) -> list[Preset]:
    """Every OMPL preset at every resolution (NAME@RES); a Python-class preset is bad input (PresetError)."""
    return [preset.with_resolution(res) for preset in presets for res in resolutions]


def run_resolution(out: Path, problems: Sequence[Problem], presets: Sequence[Preset],
                   resolutions: Sequence[float | str] = DEFAULT_RESOLUTIONS, config: SuiteConfig = SuiteConfig(),
                   *, resume: bool = False, force: bool = False, executor: Any = None,
                   command: str | None = None) -> pd.DataFrame:
    """Run the resolution variants into ``out`` (a normal result folder) and write out/resolution.md; the table."""
    suite = SuiteRun.prepare(out, problems, variants(presets, resolutions), config, resume=resume, force=force,
                             command=command)
    runs = suite.execute(executor)
    table = resolution_table(runs)
    (Path(out) / "resolution.md").write_text(
        "# Motion resolution as a measured choice\n\n" + render_resolution(table) + "\n", encoding="utf-8")
    table.to_csv(Path(out) / "resolution.csv", index=False)
    return table


def resolution_table(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per preset (configuration): planner, checker, resolution_rad, runs, valid rate [Wilson 95 %],
    median time_s and checks over valid runs, and ``strongest``: the fastest configuration of its planner and
    checker among those with the highest valid rate."""
    solvable = runs["solvable"].astype("boolean").fillna(True).to_numpy(dtype=bool) if "solvable" in runs else True
    runs = runs[solvable]
    rows = []
    for preset, g in runs.groupby("preset", sort=True):
        valid = g["solved"].astype("boolean").fillna(False) & g["valid"].astype("boolean").fillna(False)
        ok = g[valid.to_numpy(dtype=bool)]
        lo, hi = wilson_interval(int(valid.sum()), len(g))
        rows.append({"preset": str(preset), "planner": str(g["planner"].iloc[0]), "checker": str(g["checker"].iloc[0]),
                     "resolution_rad": float(g["resolution_rad"].iloc[0]), "runs": len(g),
                     "valid_rate": float(valid.mean()), "valid_lo": lo, "valid_hi": hi,
                     "time_s_median": float(ok["time_s"].median()) if len(ok) else np.nan,
                     "checks_median": float(ok["checks"].median()) if len(ok) else np.nan})
    table = pd.DataFrame(rows)
    if table.empty:
        return table.assign(strongest=pd.Series(dtype=bool))
    table["strongest"] = False
    for _, g in table.groupby(["planner", "checker"]):
        best = g[np.isclose(g["valid_rate"], g["valid_rate"].max())]
        table.loc[best["time_s_median"].idxmin() if best["time_s_median"].notna().any() else best.index[0],
                  "strongest"] = True
    return table.sort_values(["planner", "checker", "resolution_rad"]).reset_index(drop=True)


def render_resolution(table: pd.DataFrame) -> str:
    """The table as markdown: valid rate with its interval, time in ms; the strongest valid configuration bold."""
    rows = [[f"**{r.preset}**" if r.strongest else r.preset, r.planner, r.checker, f"{r.resolution_rad:.3g}", r.runs,
             f"{r.valid_rate:.3f} [{r.valid_lo:.3f}, {r.valid_hi:.3f}]", f"{r.time_s_median * 1e3:.3g}",
             f"{r.checks_median:.0f}"] for r in table.itertuples()]
    lines = [render_table(pd.DataFrame(rows, columns=["configuration", "planner", "checker", "resolution (rad)", "runs",
                                                      "valid [Wilson 95 %]", "time (ms)", "checks"]), "md",
                          "lllrrlrr")]
    lines += ["", "valid = solved and passing the strict FCL re-check (the problem's resolution / 10, the same for every "
              "configuration); time and checks: medians over valid runs; **bold**: per planner and checker, the fastest "
              "configuration among those with the highest valid rate."]
    return "\n".join(lines)
