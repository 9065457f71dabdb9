"""fluidbench.studies.scaling: the seeded wall scenes and a tiny scaling run end to end."""


import numpy as np
import pandas as pd

from fluidbench.analysis import scaling_fit as F
from fluidbench.studies import scaling as S
from fluidbench.world.problem import parse_problem


def test_scenes_are_nested_valid_and_seeded():
    big = S.scaling_problem(64)
    small = S.scaling_problem(8)
    assert big["obstacles"][:8] == small["obstacles"]
    assert S.scaling_problem(8, scene_seed=2)["obstacles"][1:] != small["obstacles"][1:]
    problem = parse_problem(big, "scaling")  # the schema's checks: start and goal valid among 64 walls
    assert len(problem.obstacles) == 64 and problem.queries[0].name == "detour"
    offsets = [w.offset for w in problem.obstacles]
    assert min(offsets) >= S.K_RANGE[0] - 1e-12 and max(offsets) <= max(S.K_RANGE[1], S.FIRST_WALL[1])
    assert problem.scene.is_valid(S.SCALING_START) and not problem.scene.is_valid([0.0, 0.0, 0.0])


def test_run_scaling_writes_table_and_plot(tmp_path):
    table = S.run_scaling(tmp_path, counts=(1, 2), runs=1, presets=("fluid", "rrtconnect"), budget_s=0.5,
                          n_boot=200)
    assert sorted(table["obstacles"].unique()) == [1, 2] and set(table["preset"]) == {"fluid", "rrtconnect"}
    for name in ("scaling.csv", "scaling.md", "scaling.png", "scaling.pdf", "runs.parquet",
                 "problems/scaling_walls_001.toml", "problems/scaling_walls_002.toml"):
        assert (tmp_path / name).is_file(), name
    fluid = table[table["preset"] == "fluid"]
    assert fluid["eval_s_median"].notna().all() and np.isfinite(fluid["eval_s_slope"]).all()
    assert table.loc[table["preset"] == "rrtconnect", "eval_s_median"].isna().all()
    again = F.scaling_table(F.scaling_runs(tmp_path), n_boot=200)
    pd.testing.assert_frame_equal(again, table)
    assert "Log-log slopes" in (tmp_path / "scaling.md").read_text()
