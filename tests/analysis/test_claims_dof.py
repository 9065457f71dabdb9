"""The "extends to higher DoF" claim (registry key "dof"): both directions, caveats, the strongest baseline, too little
evidence, not measured; and its row in the claims table of the committed suite."""

import math
import re

import pandas as pd
import pytest

from fluidbench.analysis import dof_fit as D
from fluidbench.analysis.claims import CAVEATS, FAILS, HOLDS, NOT_MEASURED, claims_table, rules_markdown
from fluidbench.analysis.claims.baselines import preset_roles
from fluidbench.analysis.claims.judges import _dof
from tests import ROOT
from tests.analysis.test_dof_fit import synthetic_runs

FLUID = "fluidbench.planning.fluid:FluidPlanner"
DOFS = (2, 3, 4, 5)


def table_of(*parts: pd.DataFrame) -> pd.DataFrame:
    return D.dof_table(D.dof_runs(pd.concat(parts, ignore_index=True)), n_boot=300)


def fluid(rate: float, valid: dict[int, int], runs: int = 20) -> pd.DataFrame:
    return synthetic_runs(rate, valid, runs, preset="fluid", seed=5).assign(planner=FLUID)


def judge(table: pd.DataFrame, preset: str = "fluid") -> dict:
    return _dof(table, preset, roles=preset_roles(table))


def test_holds_when_as_valid_at_every_n_and_growing_no_faster():
    row = judge(table_of(fluid(0.1, {n: 20 for n in DOFS}), synthetic_runs(0.1, {n: 20 for n in DOFS}, preset="rrt")))
    assert row["verdict"] == HOLDS and row["compared"] == "rrt" and row["key"] == "dof"
    assert "n = 4: 20/20" in row["evidence"] and row["claim"] == "extends to higher DoF"


def test_does_not_hold_when_less_valid_at_one_n():
    row = judge(table_of(fluid(0.1, {2: 20, 3: 20, 4: 2, 5: 20}), synthetic_runs(0.1, {n: 20 for n in DOFS},
                                                                                  preset="rrt")))
    assert row["verdict"] == FAILS and row["evidence"].startswith("less valid than rrt at n = 4;")


def test_caveats_when_time_grows_faster_or_growth_is_unmeasured():
    faster = judge(table_of(fluid(0.8, {n: 20 for n in DOFS}), synthetic_runs(0.0, {n: 20 for n in DOFS},
                                                                              preset="rrt")))
    assert faster["verdict"] == CAVEATS and "grows faster" in faster["evidence"]
    factor = re.search(r"; time x(\d+\.\d+) per link \(rrt: x(\d+\.\d+)\)$", faster["headline"])
    assert factor and float(factor[1]) == pytest.approx(math.exp(0.8), rel=0.1)  # the synthetic rates 0.8 and 0
    assert float(factor[2]) == pytest.approx(1.0, abs=0.1)
    # no valid run beyond n = 2 on either side: never separated-worse, but the subject's growth has no fit
    sparse = judge(table_of(fluid(0.1, {2: 20, 3: 0}), synthetic_runs(0.1, {2: 20, 3: 0}, preset="rrt")))
    assert sparse["verdict"] == CAVEATS and "growth not measured" in sparse["evidence"]


def test_judged_against_the_most_valid_baseline():
    table = table_of(fluid(0.1, {n: 12 for n in DOFS}), synthetic_runs(0.1, {n: 10 for n in DOFS}, preset="weak"),
                     synthetic_runs(0.1, {n: 20 for n in DOFS}, preset="strong", seed=4))
    row = judge(table)
    assert row["compared"] == "strong" and row["verdict"] == FAILS  # 12/20 vs 20/20: separated Wilson intervals
    without = judge(table[table["preset"] != "strong"])
    assert without["compared"] == "weak" and without["verdict"] == HOLDS


def test_inconclusive_below_the_minimum_evidence():
    row = judge(table_of(fluid(0.1, {n: 5 for n in DOFS}, runs=5), synthetic_runs(0.1, {n: 5 for n in DOFS}, runs=5,
                                                                                   preset="rrt")))
    assert row["verdict"] == "inconclusive (n = 5)" and "would read 'holds'" in row["evidence"]


def test_not_measured():
    both = table_of(fluid(0.1, {2: 20}), synthetic_runs(0.1, {2: 20}, preset="rrt"))
    assert _dof(None, "fluid")["verdict"] == NOT_MEASURED
    assert judge(both, "fluid_paper")["evidence"] == "fluid_paper is not in the DoF run"
    assert judge(both[both["preset"] == "fluid"])["evidence"] == "no baseline in the DoF run"


@pytest.mark.parametrize("given", [False, True])
def test_the_claims_table_row_with_and_without_a_dof_run(given):
    dof = ROOT / "results/dof" if given else None
    table = claims_table(ROOT / "results/suite", dof=dof, n_boot=200)
    rows = table[table["key"] == "dof"]
    assert set(rows["preset"]) == {"fluid", "fluid_paper"}
    assert rows.index.min() == len(table) - 2  # the last claim of the table
    fluid_row = rows[rows["preset"] == "fluid"].iloc[0]
    assert (fluid_row["verdict"] == NOT_MEASURED) != given
    assert "**extends to higher DoF**" in rules_markdown()


def test_claims_dof_flag_names_a_folder_that_is_not_a_result(tmp_path, capsys):
    from fluidbench.cli import main

    assert main(["claims", str(ROOT / "results/suite"), "--dof", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--dof" in err and "fluidbench dof --out DIR" in err
