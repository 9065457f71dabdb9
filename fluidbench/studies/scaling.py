"""Cost against the number of obstacles (issue 5, the paper's "cost proportional to the number of obstacles").

The paper (ACRA 2012, Sec. 5) says the velocity "needs to be performed for each obstacle avoided, such that the
computational cost of the algorithm is proportional to the number of obstacles". :func:`run_scaling` measures it:

- Scenes (:func:`scaling_problem`): the paper's 3R arm (links 1 m, width 0.04 m) and N = 1 .. 64 walls, nested (scene
  N holds the first N walls of one seeded sequence), all with the same query. Wall 0 is fixed at x = 2.5 m
  (direction beta = 0): it blocks the straight C-space line of the query, which passes within 0.15 rad of the
  fully stretched pose pointing at +x (tip at x = 3 m), so every scene needs a detour. Walls 1.. have a direction beta ~ U[-pi, pi) and a distance
  k ~ U[2.2, 2.9] m from the base (numpy ``default_rng(scene_seed)``; a draw that would put the start or goal in
  collision or inside an inflated wall model is drawn again). Only the tip can reach a wall at k > 2.025 m, so
  every wall gives one 3-D C-obstacle (the paper's "link 3" set) and its 2 pi periodic images: no elliptic
  columns, and the paper's ellipsoid model applies (its acos argument stays in [-1, 1]).
  Query: start (-1.2, 0.6, -1.0) rad, goal (1.0, -0.8, 1.1) rad (tip 2.11 m and 1.97 m from the base). Not
  goal = -start: start, goal and wall 0's model centre (0, 0, 0) on one line put the flow on the front stagnation
  point (the paper's own query has the same degeneracy, docs/design.md), which fluid_paper does not survive at any N.
  Walls rather than boxes: a box's model is synthesised on a C-space grid (~8 s per box), 64 boxes would cost
  ~8 min of setup per run.
- The suite: every scene x presets (default fluid, fluid_paper, rrtconnect, rrtconnect_exact) x ``runs``, run by
  the harness (:class:`fluidbench.bench.suite.SuiteRun`, each run in a fresh worker process), so the numbers are the
  benchmark's.
- Per (preset, N) (:func:`scaling_table`): time per query = median time_s over valid runs (a failed run's time
  is not the cost of a plan); time per velocity evaluation = time_s / info.field_evals over every run that
  evaluated the field (fluid presets; a failed integration still evaluated the field). Both with seeded bootstrap
  95 % intervals of the median. RRTConnect (beside it, on the same scenes): time per query and time per FCL check
  (time_s / checks).
- The log-log slope (:func:`fit_loglog_slope`): numpy.polyfit(log N, log median, 1) over the counts that have
  data; its 95 % interval from a stratified bootstrap (the runs of each N resampled with replacement, the medians
  and the fit recomputed). Slope 1 = linear growth, the paper's claim; the claims report
  (:mod:`fluidbench.analysis.claims`) judges it. A cost a + b N has a log-log slope below 1 wherever a matters, so the
  slope over N >= TAIL_MIN (8) is reported beside it (the "tail" slope).

Outputs of :func:`run_scaling` in out_dir: problems/scaling_walls_NNN.toml, the run files of the suite
(runs.parquet, runs.csv, paths.parquet, runs.jsonl, meta.json, summary.md), scaling.csv / scaling.md (the table),
scaling.png / scaling.pdf (:func:`plot_scaling`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from fluidbench.analysis.scaling_fit import NAME, plot_scaling, render_scaling, scaling_runs, scaling_table

__all__ = [
    "SCALING_COUNTS",
    "SCALING_GOAL",
    "SCALING_PRESETS",
    "SCALING_START",
    "run_scaling",
    "scaling_problem",
    "scaling_walls",
    "write_scaling_problems",
]

SCALING_COUNTS: tuple[int, ...] = (1, 2, 4, 8, 16, 32, 64)
SCALING_PRESETS: tuple[str, ...] = ("fluid", "fluid_paper", "rrtconnect", "rrtconnect_exact")
SCALING_START = (-1.2, 0.6, -1.0)
SCALING_GOAL = (1.0, -0.8, 1.1)
LINKS = (1.0, 1.0, 1.0)
WIDTH = 0.04
FIRST_WALL = (0.0, 2.5)
"""(beta rad, k m) of wall 0: x = 2.5 m, across the straight line of the query."""
K_RANGE = (2.2, 2.9)
MODEL_INFLATION_M = WIDTH / 2 + 0.005
"""How much the fluid presets inflate a wall (half the link width + 5 mm margin): start/goal must stay outside."""


# ------------------------------------------------------------------------------------------------ scenes
def _tip(q: Sequence[float]) -> np.ndarray:
    return np.array([sum(l * math.cos(a) for l, a in zip(LINKS, q)), sum(l * math.sin(a) for l, a in zip(LINKS, q))])


def _clear(beta: float, k: float) -> bool:
    """The start and goal tips (the arm's farthest points) keep clear of the wall's inflated model."""
    u = np.array([math.cos(beta), math.sin(beta)])
    return all(float(_tip(q) @ u) < k - MODEL_INFLATION_M - 0.01 for q in (SCALING_START, SCALING_GOAL))


def scaling_walls(count: int, scene_seed: int = 1) -> list[tuple[float, float]]:
    """The first `count` walls of the seeded sequence, as (beta rad, k m): wall 0 fixed, then seeded draws."""
    if count < 1:
        raise ValueError("count must be >= 1")
    rng = np.random.default_rng(scene_seed)
    walls = [FIRST_WALL]
    while len(walls) < count:
        beta, k = float(rng.uniform(-math.pi, math.pi)), float(rng.uniform(*K_RANGE))
        if _clear(beta, k):
            walls.append((beta, k))
    return walls


def scaling_problem(count: int, scene_seed: int = 1) -> dict[str, Any]:
    """The problem table (TOML contents, docs/problems.md schema) of the scene with `count` walls."""
    walls = scaling_walls(count, scene_seed)
    return {
        "name": NAME.format(count),
        "family": "scaling",
        "description": (f"Scaling scene: the paper's 3R arm and {count} wall(s) (wall 0 at x = 2.5 m, the rest seeded "
                        f"with scene_seed {scene_seed}, k in [{K_RANGE[0]}, {K_RANGE[1]}] m); the same query in "
                        "every scene"),
        "arm": {"links": list(LINKS), "width": WIDTH},
        "obstacles": [{"type": "wall", "point": [k * math.cos(b), k * math.sin(b)], "normal": [-math.cos(b), -math.sin(b)]}
                      for b, k in walls],
        "queries": [{"name": "detour", "start": list(SCALING_START), "goal": list(SCALING_GOAL)}],
    }


def write_scaling_problems(out_dir: Path, counts: Sequence[int] = SCALING_COUNTS, scene_seed: int = 1) -> list[Path]:
    """Write problems/scaling_walls_NNN.toml for every count into out_dir; returns the files (checked by loading)."""
    import tomli_w

    from fluidbench.world.problem import load_problem

    folder = Path(out_dir) / "problems"
    folder.mkdir(parents=True, exist_ok=True)
    files = []
    for count in counts:
        path = folder / f"{NAME.format(count)}.toml"
        path.write_text("# generated by fluidbench.studies.scaling.write_scaling_problems\n"
                        + tomli_w.dumps(scaling_problem(count, scene_seed)), encoding="utf-8")
        load_problem(path)  # the schema's checks: valid start and goal in every scene
        files.append(path)
    return files


# ------------------------------------------------------------------------------------------------ the run
def run_scaling(out_dir: str | Path, counts: Sequence[int] = SCALING_COUNTS, runs: int = 10, seed: int = 1,
                presets: Sequence[str] = SCALING_PRESETS, budget_s: float = 1.0, scene_seed: int = 1,
                executor: Any = None, formats: Sequence[str] = ("png", "pdf"), resume: bool = False,
                force: bool = False, n_boot: int = 2000) -> pd.DataFrame:
    """Run the scaling suite into out_dir and return :func:`scaling_table` (also written as scaling.csv/.md, and
    plotted as scaling.png/.pdf). counts: obstacle counts (each >= 1, distinct); runs per (scene, preset); run i
    seeded seed + i; budget_s per solve; scene_seed draws the walls; executor: as for the harness (default one fresh
    worker process per run, sequential); resume/force: as ``fluidbench run``.
    """
    import shlex

    from fluidbench.bench.jobs import SuiteConfig
    from fluidbench.bench.store import check_writable
    from fluidbench.bench.suite import SuiteRun
    from fluidbench.planning.registry import resolve_presets
    from fluidbench.world.problem import load_problems

    counts = sorted({int(c) for c in counts})
    if not counts or counts[0] < 1:
        raise ValueError("counts must be integers >= 1")
    out = Path(out_dir)
    check_writable(out)  # before the scene files are written into it
    files = write_scaling_problems(out, counts, scene_seed)
    problems = load_problems(files)
    chosen = resolve_presets(list(presets))
    config = SuiteConfig(runs=runs, budget_s=budget_s, seed=seed, suite="scaling")
    command = shlex.join(["fluidbench.studies.scaling.run_scaling", str(out), "--counts", ",".join(map(str, counts)),
                          "--runs", str(runs), "--seed", str(seed), "--budget", repr(budget_s),
                          "--scene-seed", str(scene_seed), "--planners", ",".join(p.name for p in chosen)])
    suite = SuiteRun.prepare(out, problems, chosen, config, resume=resume, force=force, command=command)
    suite.execute(executor)
    table = scaling_table(scaling_runs(out), n_boot=n_boot)
    table.to_csv(out / "scaling.csv", index=False)
    (out / "scaling.md").write_text(render_scaling(table) + "\n", encoding="utf-8")
    plot_scaling(table, out / "scaling", formats)
    return table
