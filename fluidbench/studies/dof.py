"""Planning with more joints (DESIGN §14, the paper's "extension to ... higher degrees-of-freedom"): `fluidbench dof`.

:func:`run_dof` measures how every planner copes as the arm gains links, on the same kind of scene for every n:

- Scenes: for each n in ``dofs`` (2-7) one scene of the walls family (:func:`fluidbench.studies.families.
  generate_family` with ``dof=n``, seed ``scene_seed``): the 3-link arm's total reach over n links, one or two walls
  beyond link 1's reach, ``queries`` random queries that are solvable and non-trivial (the straight segment is
  not valid), labelled by the reference planner (:class:`fluidbench.studies.labels.Reference`). Written to
  out_dir/problems/walls[-dofN]-SEED-000.toml.
- The suite: every scene x presets (default fluid, rrtconnect_exact, rrtconnect_exact@ompl, prm_exact) x ``runs``,
  run by the harness (:class:`fluidbench.bench.suite.SuiteRun`), so the numbers are the benchmark's; a preset that
  cannot plan an n-link arm is measured as it fails (its status and message are in the runs).
- Per (preset, n) (:func:`fluidbench.analysis.dof_fit.dof_table`): the valid share (Wilson 95 %), the median time of
  the valid runs (bootstrap 95 %), and per preset the growth rate: the slope of log median time against n (an
  exponential's rate per link, bootstrap 95 %).

Outputs in out_dir: problems/*.toml, the run files of the suite (runs.parquet, runs.csv, paths.parquet, runs.jsonl,
meta.json, summary.md), dof.csv / dof.md (the table) and dof.png / dof.pdf (:func:`fluidbench.analysis.dof_fit.
plot_dof`). The claims report judges "extends to higher DoF" from the folder (``fluidbench claims DIR --dof OUT``).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from fluidbench.analysis.dof_fit import dof_runs, dof_table, plot_dof, render_dof
from fluidbench.studies.labels import Reference

__all__ = ["DOF_DOFS", "DOF_FAMILY", "DOF_PRESETS", "run_dof", "write_dof_problems"]

DOF_DOFS: tuple[int, ...] = (2, 3, 4, 5, 6, 7)
DOF_PRESETS: tuple[str, ...] = ("fluid", "rrtconnect_exact", "rrtconnect_exact@ompl", "prm_exact")
DOF_FAMILY = "walls"
"""The scene kind of every n (fluidbench.studies.families)."""


def write_dof_problems(out_dir: str | Path, dofs: Sequence[int] = DOF_DOFS, queries: int = 5, scene_seed: int = 1,
                       reference: Reference = Reference()) -> list[Path]:
    """One walls scene per n in ``dofs`` with ``queries`` labelled non-trivial solvable queries, written into
    out_dir/problems/ (the generator's file names); returns the files, in the order of ``dofs``."""
    from fluidbench.studies.families import generate_family

    folder = Path(out_dir) / "problems"
    return [generate_family(DOF_FAMILY, 1, scene_seed, folder, queries=queries, reference=reference, dof=n)[0]
            for n in dofs]


def run_dof(out_dir: str | Path, dofs: Sequence[int] = DOF_DOFS, queries: int = 5, runs: int = 10,
            presets: Sequence[str] = DOF_PRESETS, budget_s: float = 1.0, seed: int = 1, scene_seed: int = 1,
            reference: Reference = Reference(), executor: Any = None, formats: Sequence[str] = ("png", "pdf"),
            resume: bool = False, force: bool = False, n_boot: int = 2000) -> pd.DataFrame:
    """Run the DoF study into out_dir and return :func:`fluidbench.analysis.dof_fit.dof_table` (also written as
    dof.csv/.md and plotted as dof.png/.pdf). dofs: numbers of links (2-7, distinct); queries per scene; runs per
    (query, preset), run i seeded seed + i; budget_s per solve (s); scene_seed draws the scenes and queries;
    reference labels the queries; executor: as for the harness (default one worker process per preset);
    resume/force: as ``fluidbench run``."""
    import shlex

    from fluidbench.bench.jobs import SuiteConfig
    from fluidbench.bench.store import check_writable
    from fluidbench.bench.suite import SuiteRun
    from fluidbench.planning.registry import resolve_presets
    from fluidbench.world.problem import load_problems

    dofs = sorted({int(n) for n in dofs})
    if not dofs:
        raise ValueError("dofs must hold at least one number of links")
    out = Path(out_dir)
    chosen = resolve_presets(list(presets))  # an unknown preset is named before anything is drawn
    check_writable(out)  # before the scene files are written into it
    files = write_dof_problems(out, dofs, queries, scene_seed, reference)
    problems = load_problems(files)
    config = SuiteConfig(runs=runs, budget_s=budget_s, seed=seed, suite="dof")
    command = shlex.join(["fluidbench", "dof", "--out", str(out), "--dofs", ",".join(map(str, dofs)),
                          "--queries", str(queries), "--runs", str(runs), "--budget", repr(budget_s),
                          "--seed", str(seed), "--scene-seed", str(scene_seed),
                          "--planners", ",".join(p.name for p in chosen)])
    suite = SuiteRun.prepare(out, problems, chosen, config, resume=resume, force=force, command=command)
    suite.execute(executor)
    table = dof_table(dof_runs(out), n_boot=n_boot)
    table.to_csv(out / "dof.csv", index=False)
    (out / "dof.md").write_text(render_dof(table) + "\n", encoding="utf-8")
    plot_dof(table, out / "dof", formats)
    return table
