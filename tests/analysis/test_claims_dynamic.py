"""The "dynamic environments" claim (fluidbench.analysis.claims): every verdict branch on synthetic episodes tables,
the strongest OMPL configuration, the evidence, and `fluidbench claims` with --dynamic and on a dynamic folder alone."""

import pandas as pd
import pytest

from fluidbench.analysis import claims as C
from fluidbench.analysis.report import wilson_interval
from fluidbench.cli import main
from tests.analysis.episodes_data import config, table
from tests.analysis.test_claims import _runs

REACHED = ["reached"] * 12


def _dynamic_row(episodes, preset="fluid"):
    rows = C.dynamic_claims_table(episodes)
    row = rows[rows["preset"] == preset]
    assert len(row) == 1 and row.iloc[0]["key"] == "dynamic"
    return row.iloc[0]


MANY = ["reached"] * 80  # 80/80 in real time: Wilson lower bound 0.954, enough to show >= 95 %


@pytest.mark.parametrize("fluid_outcomes, fluid_p99, verdict", [
    (MANY, 0.002, C.HOLDS),                                             # as good, always within dt, enough episodes
    (["reached"] * 72 + ["collision"] * 8, 0.002, C.HOLDS),             # 72/80 vs 12/12: intervals overlap
    (REACHED, 0.002, C.CAVEATS),                                        # 12/12 in real time: [0.76, 1], too few
    (MANY, [0.002] * 78 + [0.05] * 2, C.CAVEATS),                       # 78/80: lower bound 0.91
    (["reached"] * 2 + ["collision"] * 10, 0.002, C.FAILS),             # 2/12 vs 12/12: separated, worse
    (REACHED, [0.002] * 1 + [0.05] * 11, C.FAILS),                      # real time in 1/12: upper bound 0.40
    (REACHED, [0.002] * 5 + [0.05] * 7, C.CAVEATS),                     # 5/12: below 50 %, but not shown below
])
def test_verdict_branches(fluid_outcomes, fluid_p99, verdict):
    episodes = table(config("fluid", "reactive", fluid_outcomes, p99=fluid_p99),
                     config("rrtconnect_exact", "on-invalid", REACHED, p99=0.004))
    assert _dynamic_row(episodes)["verdict"] == verdict


def test_the_verdict_function_on_its_own():
    assert C.dynamic_verdict((12, 12), (12, 12), (80, 80)) == C.HOLDS
    assert C.dynamic_verdict((12, 12), (12, 12), (73, 73)) == C.HOLDS  # the fewest episodes that can show 95 %
    assert C.dynamic_verdict((12, 12), (12, 12), (72, 72)) == C.CAVEATS
    assert C.dynamic_verdict((12, 12), (12, 12), (1, 12)) == C.FAILS
    assert C.dynamic_verdict((12, 12), (12, 12), (3, 12)) == C.CAVEATS  # upper bound 0.53: not shown below 50 %
    assert C.dynamic_verdict((12, 12), (12, 12), (0, 4)) == C.FAILS  # upper bound 0.49
    assert C.dynamic_verdict((2, 12), (12, 12), (80, 80)) == C.FAILS
    assert C.dynamic_verdict((12, 12), (2, 12), (80, 80)) == C.HOLDS  # better counts as not worse
    assert C.dynamic_verdict((0, 0), (12, 12), (80, 80)) == C.NOT_MEASURED
    assert C.dynamic_verdict((12, 12), None, (80, 80)) == C.NOT_MEASURED
    assert C.dynamic_verdict((12, 12), (12, 12), (0, 0)) == C.FAILS  # nothing timed: not real time
    # a custom threshold moves with the interval, not with the point estimate
    assert C.dynamic_verdict((12, 12), (12, 12), (12, 12), holds_share=0.75) == C.HOLDS  # lower bound 0.757
    assert C.dynamic_verdict((12, 12), (12, 12), (12, 12), holds_share=0.76) == C.CAVEATS
    assert C.dynamic_verdict((12, 12), (12, 12), (5, 12), fails_share=0.7) == C.FAILS  # upper bound 0.68
    # a bound exactly at a threshold: the lower bound counts for "holds", the upper bound does not fail
    lo, hi = wilson_interval(12, 12)[0], wilson_interval(5, 12)[1]
    assert C.dynamic_verdict((12, 12), (12, 12), (12, 12), holds_share=lo) == C.HOLDS
    assert C.dynamic_verdict((12, 12), (12, 12), (5, 12), fails_share=hi) == C.CAVEATS
    # episodes, not successes, decide "not measured"; a baseline of one episode or none reached is a baseline
    assert C.dynamic_verdict((12, 12), (0, 0), (80, 80)) == C.NOT_MEASURED
    assert C.dynamic_verdict((12, 12), (0, 12), (80, 80)) == C.HOLDS
    assert C.dynamic_verdict((12, 12), (1, 1), (80, 80)) == C.HOLDS
    assert C.dynamic_verdict((0, 12), (12, 12), (80, 80)) == C.FAILS  # none reached: measured, and worse
    assert C.dynamic_verdict((12, 12), (12, 12), (0, 3)) == C.CAVEATS  # none of 3 in real time: upper bound 0.56


def test_identical_runs_either_side_of_the_threshold_give_one_verdict():
    """The two default runs of 2026-12-15 15:22 UTC: 34/36 and 36/36 episodes in real time (box scenes near dt)."""
    assert C.dynamic_verdict((34, 36), (35, 36), (34, 36)) == C.dynamic_verdict((34, 36), (35, 36), (36, 36)) \
        == C.CAVEATS


def test_not_measured_without_episodes_or_baseline():
    runs = _runs({"fluid": {}, "rrtconnect": {}})
    row = C.claims_table(runs).set_index("key").loc["dynamic"]
    assert row["verdict"] == C.NOT_MEASURED and "no dynamic folder" in row["evidence"]
    alone = table(config("fluid", "reactive", REACHED))
    row = _dynamic_row(alone)
    assert row["verdict"] == C.NOT_MEASURED and "no OMPL configuration" in row["evidence"]
    only_ompl = table(config("rrtconnect_exact", "on-invalid", REACHED))
    none = C.dynamic_claims_table(only_ompl)
    assert none["preset"].tolist() == ["-"] and none["verdict"].tolist() == [C.NOT_MEASURED]
    other = table(config("fluid", "reactive", REACHED), config("rrtconnect_exact", "on-invalid", REACHED))
    row = C.claims_table(_runs({"fluid": {}, "rrtconnect": {}}), dynamic=other.assign(preset=other["preset"].replace(
        "fluid", "fluid_paper"))).set_index("key").loc["dynamic"]
    assert row["verdict"] == C.NOT_MEASURED and "fluid has no episodes" in row["evidence"]


def test_the_strongest_baseline_has_the_highest_success_then_fewest_collisions():
    fluid = config("fluid", "reactive", ["reached"] * 9 + ["collision"] * 3)
    every = config("rrtconnect_exact", "every-tick", ["reached"] * 11 + ["collision"])
    lazy = config("rrtconnect_exact", "on-invalid", ["reached"] * 11 + ["timeout"])
    weak = config("rrtconnect", "on-invalid", ["reached"] * 4 + ["timeout"] * 8)
    row = _dynamic_row(table(fluid, every, lazy, weak))
    assert row["compared"] == "rrtconnect_exact/on-invalid"  # 11/12 each; no collision beats one
    lo, hi = wilson_interval(9, 12)
    assert f"reached 9/12 = 0.75 [{lo:.2f}, {hi:.2f}], 3 collisions" in row["evidence"]
    lo, hi = wilson_interval(11, 12)
    assert f"rrtconnect_exact/on-invalid (exact checker): reached 11/12 = 0.92 [{lo:.2f}, {hi:.2f}]" in row["evidence"]
    assert "intervals overlap" in row["evidence"]
    assert "rrtconnect/on-invalid 4/12" in row["evidence"] and "rrtconnect_exact/every-tick 11/12" in row["evidence"]
    assert ("real time: compute p99 <= dt in 12/12 episodes (100 % [76, 100]; holds needs the lower bound >= 95 %)"
            in row["evidence"])
    assert row["verdict"] == C.CAVEATS  # not worse, every episode in real time, but 12 cannot show >= 95 %


def test_per_speed_scale_evidence_and_latency_note():
    rows = []
    for scale, k in ((1.0, 12), (2.0, 3)):
        rows += [config("fluid", "reactive", ["reached"] * k + ["collision"] * (12 - k), speed_scale=scale),
                 config("rrtconnect_exact", "on-invalid", REACHED, speed_scale=scale)]
    row = _dynamic_row(table(*rows))
    assert "x1 12/12 vs 12/12; x2 3/12 vs 12/12" in row["evidence"]
    assert "latency none: commands act at once" in row["evidence"]
    assert row["verdict"] == C.FAILS  # 15/24 pooled: [0.43, 0.79], below 24/24: [0.86, 1.00]
    assert wilson_interval(15, 24)[1] < wilson_interval(24, 24)[0]


def test_claims_cli_with_dynamic_and_alone(dynamic_dir, tmp_path, capsys):
    runs_dir = tmp_path / "runs"
    runs_dir.mkdir()
    _runs({"fluid": {}, "rrtconnect": {}}).to_parquet(runs_dir / "runs.parquet")
    assert main(["claims", str(runs_dir), "--dynamic", str(dynamic_dir)]) == 0
    claims = pd.read_csv(runs_dir / "claims.csv")
    row = claims.set_index("key").loc["dynamic"]
    assert row["verdict"] != C.NOT_MEASURED and row["compared"] == "rrtconnect_exact/on-invalid"
    assert "dynamic environments" in capsys.readouterr().out
    assert main(["claims", str(dynamic_dir)]) == 0  # alone: the dynamic claim only
    alone = pd.read_csv(dynamic_dir / "claims.csv")
    assert alone["key"].tolist() == ["dynamic"] and alone["preset"].tolist() == ["fluid"]
    assert alone["verdict"].iloc[0] == row["verdict"]
    assert (dynamic_dir / "claims.md").read_text().startswith("# The paper's claims, measured\n\nFrom the episodes")
    capsys.readouterr()
    assert main(["claims", str(dynamic_dir), "--compare", str(dynamic_dir)]) == 0
    assert "1 of 1 verdicts identical" in capsys.readouterr().out


def test_claims_cli_bad_dynamic_folders(dynamic_dir, tmp_path, capsys):
    runs_dir = tmp_path / "runs"
    runs_dir.mkdir()
    _runs({"fluid": {}, "rrtconnect": {}}).to_parquet(runs_dir / "runs.parquet")
    assert main(["claims", str(runs_dir), "--dynamic", str(tmp_path / "nowhere")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--dynamic: not a dynamic folder" in err
    assert not (runs_dir / "claims.md").exists()
    assert main(["claims", str(dynamic_dir), "--dynamic", str(dynamic_dir)]) == 2
    assert "--dynamic: " in capsys.readouterr().err


@pytest.mark.parametrize("fluid_episodes, baseline_episodes, expected", [
    (1, 12, "inconclusive (n = 1)"),      # one episode: 1/1 reached used to read "holds with caveats"
    (2, 12, "inconclusive (n = 2)"),      # 0/2 in real time used to read "holds with caveats" too
    (12, 9, "inconclusive (n = 9)"),      # the baseline is judged by the same rule
    (10, 10, C.FAILS),                    # at the minimum: a verdict (0/10 in real time: upper bound 0.28)
])
def test_the_dynamic_claim_needs_the_minimum_of_episodes_on_both_sides(fluid_episodes, baseline_episodes, expected):
    episodes = table(config("fluid", "reactive", ["reached"] * fluid_episodes, p99=0.05),
                     config("rrtconnect_exact", "on-invalid", ["reached"] * baseline_episodes, p99=0.004))
    row = _dynamic_row(episodes)
    assert row["verdict"] == expected
    if expected.startswith("inconclusive"):
        assert row["evidence"].startswith("too little evidence (a verdict needs at least 10 runs")
