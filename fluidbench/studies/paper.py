"""The paper (ACRA 2012), reproduced: ``fluidbench paper`` -> results/paper/ (figures and one table; the committed
reference results are results/reference/, rewritten only by ``fluidbench paper --out results/reference``).

The paper's cases, each planned by its method as published (``fluid_paper``), by the improved fluid planner
(``fluid``) and by OMPL's RRT*, PRM, RRTConnect (FCL and exact checker) and BIT* (PAPER_PRESETS), through the
benchmark harness (every run in a fresh worker process, the strict FCL re-check, the shared metrics;
:class:`fluidbench.bench.suite.SuiteRun`):

- Fig. 8: free space (problems/free_space.toml, query ``paper``: straight down to straight up).
- Figs. 9-10: walls at x = +-1.25 m (problems/paper_walls.toml, query ``paper``): arm frames and the C-space path.
- Fig. 11: the alternative final pose (problems/paper_walls.toml, query ``alt_goal``; the paper does not give its
  angles, the goal is our reading, see the problem file).
- Fig. 7: the rounded cube of eq. 7, q_i = cbrt(s_i), **planned outside the FCL benchmark**
  (:mod:`fluidbench.studies.eq7`: validity in the suite is always FCL's, and no workspace obstacle has this
  C-obstacle; the sampling planners are not run on it, the table says so).

Outputs (out_dir): runs.parquet / runs.csv / paths.parquet / meta.json / summary.md (the suite), table.md /
table.csv / table.tex (the reproduction table: :func:`paper_table`), eq7.json (the Fig. 7 numbers), figures/
fig07_rounded_cube, fig08_free_space, fig09_walls, fig10_cspace_walls, fig11_alt_goal (PNG + PDF each).
"""

from __future__ import annotations

import json
import math
import shutil
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from fluidbench.analysis.render import render_table
from fluidbench.analysis.stats import Stat, interval_text, solved_mask, valid_mask, wilson_interval
from fluidbench.studies.eq7 import (
    CUBE_GOAL,
    CUBE_START,
    FORMATS,
    CubeDemo,
    cube_root_demo,
    cube_workspace_bounds,
    plot_cube_demo,
)

__all__ = [
    "CASES",
    "CUBE_GOAL",
    "CUBE_START",
    "PAPER_PRESETS",
    "CubeDemo",
    "PaperCase",
    "cube_root_demo",
    "cube_workspace_bounds",
    "paper_table",
    "plot_cube_demo",
    "render_paper_table",
    "reproduce_paper",
]

PAPER_PRESETS: tuple[str, ...] = ("fluid_paper", "fluid", "rrtstar", "prm", "rrtconnect", "rrtconnect_exact", "bitstar")


@dataclass(frozen=True)
class PaperCase:
    """One of the paper's figures as a (problem file, query) of the suite."""

    figure: str
    stem: str
    problem_file: str
    problem: str
    query: str
    title: str
    frames: int


CASES: tuple[PaperCase, ...] = (
    PaperCase("Fig. 8", "fig08_free_space", "problems/free_space.toml", "free_space", "paper",
              "free space (walls not considered): straight down to straight up", 4),
    PaperCase("Figs. 9-10", "fig09_walls", "problems/paper_walls.toml", "paper_walls", "paper",
              "walls at x = ±1.25 m: straight down to straight up", 6),
    PaperCase("Fig. 11", "fig11_alt_goal", "problems/paper_walls.toml", "paper_walls", "alt_goal",
              "walls at x = ±1.25 m: the alternative final pose (our reading)", 4),
)


# --------------------------------------------------------------------------------------------- the table
def paper_table(runs: pd.DataFrame, demo: CubeDemo | None = None, cases: Sequence[PaperCase] = CASES,
                n_boot: int = 2000, seed: int = 0) -> pd.DataFrame:
    """One row per (case, preset): runs, solved and valid (Wilson 95 %), and median [bootstrap 95 %] of time_s and
    verified_s = time_s + recheck_s (valid runs: stats.VALID_TIME_RULE), path_length, path_length_simplified,
    smoothness (solved runs) and checks (all runs); then the Fig. 7 rows (the demonstration and the planners not
    run)."""
    rows = []
    for case in cases:
        sel = runs[(runs["problem"].astype(str) == case.problem) & (runs["query"].astype(str) == case.query)]
        for preset in [p for p in PAPER_PRESETS if p in set(sel["preset"].astype(str))] + sorted(
                set(sel["preset"].astype(str)) - set(PAPER_PRESETS)):
            g = sel[sel["preset"].astype(str) == preset]
            solved, valid = solved_mask(g), valid_mask(g)
            row: dict[str, Any] = {"figure": case.figure, "case": f"{case.problem} / {case.query}", "preset": preset,
                                   "runs": len(g), "solved": int(solved.sum()), "valid": int(valid.sum())}
            row["solved_lo"], row["solved_hi"] = wilson_interval(row["solved"], len(g))
            row["valid_lo"], row["valid_hi"] = wilson_interval(row["valid"], len(g))
            columns = {"time_s": g["time_s"][valid], "verified_s": (g["time_s"] + g["recheck_s"])[valid],
                       "path_length": g["path_length"][solved],
                       "path_length_simplified": g["path_length_simplified"][solved],
                       "smoothness": g["smoothness"][solved], "checks": g["checks"]}
            for name, values in columns.items():
                stat = Stat.of(values, n_boot=n_boot, seed=seed)
                row[f"{name}_median"], row[f"{name}_lo"], row[f"{name}_hi"] = stat.median, stat.lo, stat.hi
            messages = g.loc[~solved, "message"].dropna().astype(str)
            row["note"] = (f"unsolved: {messages.iloc[0]}" if len(messages) and messages.iloc[0] else "")
            rows.append(row)
    if demo is not None:
        st = demo.stats
        row = {"figure": "Fig. 7", "case": "rounded cube, eq. 7 (C-space only)", "preset": "fluid flow, eq. 7 map",
               "runs": 1, "solved": int(st["reached_s_streamline"]), "valid": math.nan,
               "path_length_median": st["path_length_rad"], "smoothness_median": st["smoothness"],
               "checks_median": 0.0,
               "note": (f"deterministic; outside the rounded cube (min (sum q^6)^(1/6) / R^(1/3) = "
                        f"{st['min_cube_level']:.3f}); ||dq/ds|| up to {st['max_dq_ds_norm']:.3g} on the samples "
                        f"(1/(3 q_i^2), unbounded at q_i = 0); eq. 11 in C-space: within "
                        f"{st['hausdorff_eq11_vs_mapped_rad']:.3f} rad of the mapped streamline")}
        rows.append(row)
        rows.append({"figure": "Fig. 7", "case": "rounded cube, eq. 7 (C-space only)",
                     "preset": ", ".join(p for p in PAPER_PRESETS if not p.startswith("fluid")),
                     "runs": 0, "solved": math.nan, "valid": math.nan,
                     "note": "not run: validity is FCL's, and no workspace obstacle has this C-obstacle (eq7.json)"})
    return pd.DataFrame(rows)


def _cell(r: pd.Series, name: str, scale: float = 1.0) -> str:
    return interval_text(r.get(f"{name}_median", math.nan), r.get(f"{name}_lo", math.nan),
                         r.get(f"{name}_hi", math.nan), scale)


def _rate(r: pd.Series, name: str) -> str:
    k = r.get(name)
    if k is None or not np.isfinite(k) or r["runs"] == 0:
        return "n/a"
    return f"{int(k)}/{int(r['runs'])} [{r[f'{name}_lo']:.2f}, {r[f'{name}_hi']:.2f}]"


HEADERS = ("figure", "case", "preset", "solved", "valid", "time (ms)", "time + re-check (ms)", "path length (rad)",
           "simplified (rad)", "smoothness", "FCL checks")


def _display_rows(table: pd.DataFrame) -> list[list[str]]:
    out = []
    for _, r in table.iterrows():
        if r["runs"] == 0:
            out.append([r["figure"], r["case"], r["preset"], "not run", "-", "-", "-", "-", "-", "-", "-"])
            continue
        if r["preset"].startswith("fluid flow"):
            out.append([r["figure"], r["case"], r["preset"], f"{int(r['solved'])}/1", "n/a (no FCL scene)", "-", "-",
                        _cell(r, "path_length"), "-", _cell(r, "smoothness"), "0"])
            continue
        out.append([r["figure"], r["case"], r["preset"], _rate(r, "solved"), _rate(r, "valid"), _cell(r, "time_s", 1e3),
                    _cell(r, "verified_s", 1e3), _cell(r, "path_length"), _cell(r, "path_length_simplified"),
                    _cell(r, "smoothness"), _cell(r, "checks")])
    return out


def render_paper_table(table: pd.DataFrame, fmt: str = "md") -> str:
    """The reproduction table: md (pipe table + notes), latex (booktabs tabular) or csv (raw)."""
    if fmt not in ("md", "latex"):
        return render_table(table, fmt)  # csv (another format: the renderer's ValueError)
    shown = pd.DataFrame(_display_rows(table), columns=list(HEADERS))
    align = "lll" + "r" * (len(HEADERS) - 3)
    if fmt == "latex":
        return render_table(shown, "latex", align)
    notes = [f"- {r['figure']} {r['case']} / {r['preset']}: {r['note']}" for _, r in table.iterrows()
             if isinstance(r.get("note"), str) and r["note"]]
    return "\n".join([render_table(shown, "md", align)] + ([""] + notes if notes else []))


TABLE_HEADER = """\
# The paper reproduced (ACRA 2012)

Generated by `fluidbench paper` ({runs} runs per case and planner, {budget:g} s budget, seed {seed}). Each case is run
by the benchmark harness: every run in a fresh worker process, every returned path re-checked with FCL at a 10x
finer resolution. `solved` / `valid` = runs solved / solved and passing the strict re-check, Wilson 95 % interval;
other cells are median [bootstrap 95 % interval of the median]: time = the harness's wall time around `solve` and
time + re-check over valid runs, path lengths (C-space, rad) and smoothness (OMPL's formula on the path
resampled every 0.05 rad, lower is smoother) over solved runs. `fluid_paper` = the paper's method as published (plus
the 1e-3 rad symmetry break), `fluid` = the improved planner; RRT* and BIT* run to the budget, PRM and RRTConnect
stop at their first solution. Fig. 7 is planned outside the FCL benchmark (see eq7.json and fluidbench/studies/paper.py).

"""


# --------------------------------------------------------------------------------------------- reproduce
def _problem_paths(cases: Sequence[PaperCase]) -> list[Path]:
    from fluidbench.planning.registry import PROJECT_ROOT

    out: list[Path] = []
    for name in dict.fromkeys(c.problem_file for c in cases):
        local = Path(name)
        out.append(local if local.is_file() else PROJECT_ROOT / name)
    return out


def _first_valid_paths(runs: pd.DataFrame, paths: pd.DataFrame, problem: str, query: str) -> dict[str, np.ndarray]:
    """preset -> the path of its lowest-numbered valid run on (problem, query)."""
    sel = runs[(runs["problem"].astype(str) == problem) & (runs["query"].astype(str) == query) & valid_mask(runs)]
    out: dict[str, np.ndarray] = {}
    keyed = {(str(r.problem), str(r.query), str(r.preset), int(r.run)): r.path for r in paths.itertuples()}
    for r in sel.sort_values("run").itertuples():
        path = keyed.get((problem, query, str(r.preset), int(r.run)))
        if str(r.preset) not in out and path is not None and len(path):
            out[str(r.preset)] = np.array([np.asarray(w, dtype=float) for w in path])
    return out


def reproduce_paper(out_dir: str | Path = "results/paper", runs: int = 10, budget_s: float = 1.0, seed: int = 1,
                    presets: Sequence[str] = PAPER_PRESETS, *, executor: Any = None, formats: Sequence[str] = FORMATS,
                    resume: bool = False, force: bool = False, keep_store: bool = False,
                    workspace_check: bool = True, n_boot: int = 2000) -> Path:
    """Regenerate the paper's cases into out_dir (default results/paper) and return out_dir.

    runs per (case, preset), run i seeded seed + i, budget_s per solve (the anytime planners use all of it);
    presets: a subset of PAPER_PRESETS (or other preset names) for quick runs; executor: as for the harness
    (default: one fresh worker process per run, sequentially); resume / force: as ``fluidbench run`` (an unfinished
    suite in out_dir is refused without one of them). keep_store=False deletes runs.jsonl once the final tables are
    written (runs.parquet and paths.parquet hold everything; the folder is meant to be committed).
    workspace_check: compute :func:`cube_workspace_bounds` for eq7.json (~5 s).
    Default settings (10 runs, 1 s, 6 presets, 3 cases) take ~2-3 min, plus ~15 s for Fig. 7 and the figures.
    """
    import shlex

    from fluidbench.analysis.plots import plot_cspace, plot_paths, preset_colors
    from fluidbench.bench.jobs import SuiteConfig
    from fluidbench.bench.suite import SuiteRun
    from fluidbench.planning.registry import resolve_presets
    from fluidbench.world.problem import load_problems

    out = Path(out_dir)
    problems = load_problems(_problem_paths(CASES))
    chosen = resolve_presets(list(presets))
    config = SuiteConfig(runs=runs, budget_s=budget_s, seed=seed, suite="paper")
    command = shlex.join(["fluidbench", "paper", "--out", str(out), "--runs", str(runs), "--budget", repr(budget_s),
                          "--seed", str(seed), "--planners", ",".join(p.name for p in chosen)])
    suite = SuiteRun.prepare(out, problems, chosen, config, resume=resume, force=force, command=command)
    frame = suite.execute(executor)
    from fluidbench.analysis.report import write_report

    write_report(out, "md")
    runs_frame = pd.read_parquet(out / "runs.parquet") if (out / "runs.parquet").is_file() else frame
    paths = pd.read_parquet(out / "paths.parquet") if (out / "paths.parquet").is_file() else pd.DataFrame(
        columns=["suite", "problem", "query", "preset", "run", "path"])
    if not keep_store:
        (out / "runs.jsonl").unlink(missing_ok=True)

    figures = out / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    by_name = {p.name: p for p in problems}
    colors = preset_colors(runs_frame["preset"].dropna())
    for case in CASES:
        sel = runs_frame[(runs_frame["problem"].astype(str) == case.problem)
                         & (runs_frame["query"].astype(str) == case.query)]
        with tempfile.TemporaryDirectory() as tmp:
            for f in plot_paths(sel, paths, Path(tmp), problems={case.problem: by_name[case.problem]},
                                frames=case.frames, formats=formats):
                shutil.move(str(f), figures / f"{case.stem}{f.suffix}")
    walls = by_name["paper_walls"]
    chosen_paths = _first_valid_paths(runs_frame, paths, "paper_walls", "paper")
    shown = {p: chosen_paths[p] for p in ("fluid_paper", "fluid", "rrtconnect") if p in chosen_paths}
    plot_cspace(walls, shown, figures / "fig10_cspace_walls", models="paper", query=walls.query("paper"),
                colors=colors, formats=formats)

    demo = cube_root_demo()
    plot_cube_demo(demo, figures / "fig07_rounded_cube", formats)
    eq7 = {"demo": demo.stats}
    if workspace_check:
        eq7["workspace_bounds"] = cube_workspace_bounds(demo.radius)
    (out / "eq7.json").write_text(json.dumps(eq7, indent=2) + "\n", encoding="utf-8")

    table = paper_table(runs_frame, demo, n_boot=n_boot)
    table.to_csv(out / "table.csv", index=False)
    (out / "table.md").write_text(TABLE_HEADER.format(runs=runs, budget=budget_s, seed=seed)
                                  + render_paper_table(table, "md") + "\n", encoding="utf-8")
    (out / "table.tex").write_text(render_paper_table(table, "latex"), encoding="utf-8")
    return out
