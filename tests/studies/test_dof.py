"""fluidbench.studies.dof: a tiny real DoF run end to end (real OMPL, the harness, generated walls scenes)."""

import pandas as pd
import pytest

from fluidbench.analysis import dof_fit as D
from fluidbench.cli import main
from fluidbench.studies import dof as S
from fluidbench.studies.labels import Reference
from fluidbench.world.problem import load_problem


def test_run_dof_writes_the_table_files_and_figure(tmp_path):
    table = S.run_dof(tmp_path, dofs=(4, 2), queries=1, runs=2, presets=("fluid", "rrtconnect_exact"),
                      budget_s=0.5, reference=Reference(iterations=20_000, seeds=1), n_boot=200)
    for name in ("dof.csv", "dof.md", "dof.png", "dof.pdf", "runs.parquet", "meta.json",
                 "problems/walls-dof2-1-000.toml", "problems/walls-dof4-1-000.toml"):
        assert (tmp_path / name).is_file(), name
    assert tuple(table.columns) == D.COLUMNS
    assert tuple(pd.read_csv(tmp_path / "dof.csv").columns) == D.COLUMNS
    for n in (2, 4):  # the scene of n links: n joints, the 3-link arm's reach, labelled solvable queries
        problem = load_problem(tmp_path / f"problems/walls-dof{n}-1-000.toml")
        reach = sum(problem.arm.links)  # the 3-link arm's: 3 lengths in [0.6, 1.2] m (links rounded to 1 mm)
        assert problem.arm.dof == n and 3 * 0.6 - 0.01 <= reach <= 3 * 1.2 + 0.01
        assert [q.solvable for q in problem.queries] == [True]
    assert sorted(table["dof"]) == [2, 2, 4, 4] and set(table["preset"]) == {"fluid", "rrtconnect_exact"}
    assert (table["runs"] == 2).all()  # 1 query x 2 runs per (preset, n)
    rrt = table[table["preset"] == "rrtconnect_exact"]
    assert (rrt["valid"] == 2).all() and rrt["time_s_median"].notna().all()
    assert rrt["growth_dofs"].iloc[0] == "2,4" and rrt["growth_lo"].iloc[0] <= rrt["growth_rate"].iloc[0] \
        <= rrt["growth_hi"].iloc[0]
    again = D.dof_table(D.dof_runs(tmp_path), n_boot=200)  # the table is what the stored runs give
    pd.testing.assert_frame_equal(again, table)
    assert "| rrtconnect_exact | 4 | 2/2 |" in (tmp_path / "dof.md").read_text()


@pytest.mark.parametrize("args, flag", [(["--dofs", "2,8"], "--dofs"), (["--dofs", "2,x"], "--dofs"),
                                        (["--queries", "0"], "--queries"), (["--runs", "0"], "--runs")])
def test_bad_flags_are_one_line_errors(tmp_path, capsys, args, flag):
    assert main(["dof", "--out", str(tmp_path / "out"), *args]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and flag in err
    assert not (tmp_path / "out").exists()
